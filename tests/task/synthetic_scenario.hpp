#pragma once
// A small, self-contained synthetic geometry for the task tests (no simulator
// dependency). Test code only: it uses std::vector freely.
//
//  - Earth: a sphere of radius 6378137 m in the Earth-fixed frame J; the
//    inertial frame I is related to J by the same ERFA model the task uses.
//  - Orbit: a great circle at 670 km altitude, in J, passing exactly over a
//    target point at t_c, moving north at the circular-orbit angular rate.
//    Position and velocity are analytic (GPS is noise-free).
//  - Markers: a square grid in the tangent plane at the target.
//  - Camera attitude: rotation about a fixed inertial axis at a constant rate
//    (so the slerp of the star tracker quaternions is exact up to rounding),
//    chosen so that the boresight looks at the target at t_c and tracks it to
//    first order.
//  - True C_EK = Rot(theta_true) C*_EK with C*_EK = E3; the star trackers report
//    q_IE of frame E, the camera reports exact pinhole centroids.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "calib/core/camera.hpp"
#include "calib/core/earth_orientation.hpp"
#include "calib/core/rotations.hpp"
#include "calib/core/sensor_samples.hpp"
#include "calib/core/types.hpp"
#include "calib/task/calibration_task.hpp"

namespace calib::test {

inline constexpr double kEarthRadius = 6378137.0;
inline constexpr double kAltitude = 670e3;
inline constexpr double kMu = 3.986004418e14;

struct Scenario {
  EarthOrientationParams eop{};
  double t_c{1000.0};
  Vec3 target_J{Vec3::Zero()};
  Vec3 up{Vec3::UnitZ()};
  Vec3 east{Vec3::UnitX()};
  Vec3 north{Vec3::UnitY()};
  double orbit_radius{kEarthRadius + kAltitude};
  double orbit_rate{0.0};
  Vec3 theta_true{Vec3::Zero()};
  Mat3 C_EK_true{Mat3::Identity()};
  CameraModel camera{};
  std::vector<CatalogueEntry> markers;
  Mat3 C_IK_c{Mat3::Identity()};  // camera attitude at t_c
  Vec3 omega_I{Vec3::Zero()};     // constant inertial rate of the camera

  Scenario() {
    const double lat = 45.0 * kRadPerDeg;
    const double lon = 30.0 * kRadPerDeg;
    up = Vec3(std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat));
    target_J = kEarthRadius * up;
    east = Vec3::UnitZ().cross(up).normalized();
    north = up.cross(east);
    orbit_rate = std::sqrt(kMu / (orbit_radius * orbit_radius * orbit_radius));
    theta_true = Vec3(8.0, -5.0, 12.0) * kRadPerArcmin;
    C_EK_true = rot_exp(theta_true);
    // 4 x 4 grid, 5 km spacing, numbered column-major from 1 as in the paper.
    for (int col = 0; col < 4; ++col) {
      for (int row = 0; row < 4; ++row) {
        CatalogueEntry e;
        e.marker_id = static_cast<std::uint32_t>(4 * col + row + 1);
        e.r_J = target_J + (col - 1.5) * 5000.0 * east + (row - 1.5) * 5000.0 * north;
        markers.push_back(e);
      }
    }
    C_IK_c = look_at_I(t_c);
    const Mat3 d = look_at_I(t_c + 1.0) * look_at_I(t_c - 1.0).transpose();
    omega_I = rot_log(d) / 2.0;
  }

  Vec3 R_J(double t) const {
    const double phi = orbit_rate * (t - t_c);
    return orbit_radius * (std::cos(phi) * up + std::sin(phi) * north);
  }
  Vec3 V_J(double t) const {
    const double phi = orbit_rate * (t - t_c);
    return orbit_radius * orbit_rate * (-std::sin(phi) * up + std::cos(phi) * north);
  }

  // Camera frame looking at the target from R_J(t): z from the scene to the
  // spacecraft, x roughly along track.
  Mat3 look_at_I(double t) const {
    const Vec3 z = (R_J(t) - target_J).normalized();
    const Vec3 x = (north - north.dot(z) * z).normalized();
    const Vec3 y = z.cross(x);
    Mat3 C_JK;
    C_JK.col(0) = x;
    C_JK.col(1) = y;
    C_JK.col(2) = z;
    return itrs_from_gcrs(eop, t).transpose() * C_JK;
  }

  Mat3 C_IK(double t) const { return rot_exp(omega_I * (t - t_c)) * C_IK_c; }
  Mat3 C_IE(double t) const { return C_IK(t) * C_EK_true.transpose(); }
  Quat q_IE(double t) const { return quaternion_from_dcm(C_IE(t)); }
  Mat3 C_JK(double t) const { return itrs_from_gcrs(eop, t) * C_IK(t); }

  // Exact centroid of marker m at exposure t; false if it misses the detector.
  bool centroid(double t, std::uint32_t image_id, const CatalogueEntry& m, MarkerCentroid& out) const {
    const Vec3 e_J = (R_J(t) - m.r_J).normalized();
    const Vec3 e_K = C_JK(t).transpose() * e_J;
    const Result<Vec2> p = project_to_focal_plane(camera, e_K);
    if (!p.ok()) return false;
    out.image_id = image_id;
    out.marker_id = m.marker_id;
    out.t_exposure_s = t;
    out.x_m = p.value.x();
    out.y_m = p.value.y();
    return true;
  }
};

// One input to the task, in a single time-ordered stream.
struct Event {
  enum class Kind { kTracker, kGps, kCentroid } kind{Kind::kTracker};
  double t{0.0};
  StarTrackerSample st{};
  GpsFix gps{};
  MarkerCentroid c{};
};

struct StreamOptions {
  int n_trackers{1};
  double tracker_period_s{0.1};
  double gps_period_s{1.0};
  double t_begin{-30.0};  // relative to t_c
  double t_end{30.0};
  double image_period_s{7.0};
  int n_images{7};        // centred on t_c
};

// All sensor samples of the pass, sorted by time (ties: trackers, GPS, centroids).
inline std::vector<Event> make_events(const Scenario& sc, const StreamOptions& o) {
  std::vector<Event> ev;
  for (int k = 0; k < o.n_trackers; ++k) {
    const double phase = 0.013 * k;  // trackers are not synchronous
    for (int i = 0;; ++i) {
      const double t = sc.t_c + o.t_begin + phase + i * o.tracker_period_s;
      if (t > sc.t_c + o.t_end) break;
      Event e;
      e.kind = Event::Kind::kTracker;
      e.t = t;
      e.st.t_s = t;
      e.st.q_IE = sc.q_IE(t);
      e.st.tracker_id = static_cast<std::uint8_t>(k);
      ev.push_back(e);
    }
  }
  for (int i = 0;; ++i) {
    const double t = sc.t_c + o.t_begin + i * o.gps_period_s;
    if (t > sc.t_c + o.t_end) break;
    Event e;
    e.kind = Event::Kind::kGps;
    e.t = t;
    e.gps.t_s = t;
    e.gps.R_J = sc.R_J(t);
    e.gps.V_J = sc.V_J(t);
    ev.push_back(e);
  }
  for (int i = 0; i < o.n_images; ++i) {
    // Exposures fall between tracker and GPS samples (interpolation is exercised).
    const double t = sc.t_c + (i - (o.n_images - 1) / 2.0) * o.image_period_s + 0.0437;
    for (const CatalogueEntry& m : sc.markers) {
      Event e;
      e.kind = Event::Kind::kCentroid;
      e.t = t;
      if (sc.centroid(t, static_cast<std::uint32_t>(i + 1), m, e.c)) ev.push_back(e);
    }
  }
  std::stable_sort(ev.begin(), ev.end(), [](const Event& a, const Event& b) { return a.t < b.t; });
  return ev;
}

inline TaskConfig make_config(const Scenario& sc, int n_trackers) {
  TaskConfig cfg;
  cfg.eop = sc.eop;
  cfg.num_trackers = n_trackers;
  cfg.onboard.camera = sc.camera;
  cfg.onboard.C_EK_model = Mat3::Identity();
  cfg.onboard.P0 = Mat3::Identity() * 1e-4;  // sigma 0.01 rad ~ 34 arcmin
  // Noise-free data: a tiny row variance makes the prior's pull negligible.
  cfg.onboard.observer.alpha = 1e-14;
  cfg.onboard.observer.beta = 1.0;
  cfg.onboard.observer.W = Vec3::Zero();
  cfg.onboard.max_iterations = 8;
  cfg.onboard.iteration_tolerance_rad = 1e-13;
  cfg.max_wait_s = 10.0;
  return cfg;
}

inline void feed(CalibrationTask& task, const Event& e) {
  switch (e.kind) {
    case Event::Kind::kTracker: task.on_input(e.st); break;
    case Event::Kind::kGps: task.on_input(e.gps); break;
    case Event::Kind::kCentroid: task.on_input(e.c); break;
  }
}

// Delivers every event stamped <= T (plus those up to T + lookahead) before
// step(T), ticks every tick_period_s from the first event to past the last.
inline void run_in_order(CalibrationTask& task, const std::vector<Event>& ev, double t0, double t1,
                         double tick_period_s, double lookahead_s = 0.0) {
  std::size_t next = 0;
  for (int i = 0;; ++i) {
    const double T = t0 + i * tick_period_s;
    while (next < ev.size() && ev[next].t <= T + lookahead_s) feed(task, ev[next++]);
    task.step(T);
    if (T > t1) break;
  }
}

}  // namespace calib::test
