#pragma once
// Synthetic imaging geometry for core tests, independent of the simulator: a
// spacecraft 670 km above a spherical Earth sweeping past a pair of markers with
// the camera aimed at their midpoint. Exact (noise-free) centroids.
#include <array>
#include <cmath>
#include <vector>

#include "calib/core/camera.hpp"
#include "calib/core/onboard_calibrator.hpp"
#include "calib/core/rotations.hpp"
#include "calib/core/types.hpp"
#include "calib/sim/random.hpp"

namespace calib::synth {

inline constexpr double kEarthRadius = 6371e3;
inline constexpr double kAltitude = 670e3;

// Camera attitude C_JK with -z_K pointing from R to target and x_K roughly along `along`.
inline Mat3 camera_attitude(const Vec3& R, const Vec3& target, const Vec3& along, double yaw) {
  const Vec3 z = (R - target).normalized();  // z_K points away from the scene
  Vec3 x = (along - along.dot(z) * z).normalized();
  const Vec3 y = z.cross(x);
  Mat3 C;
  C.col(0) = x;
  C.col(1) = y;
  C.col(2) = z;
  return C * rot_exp(Vec3(0, 0, yaw));
}

struct SyntheticImage {
  Mat3 C_JE;   // true star tracker attitude
  Vec3 R_J;    // spacecraft position
};

struct SyntheticScene {
  CameraModel camera;
  std::vector<Vec3> markers;          // ground positions, J
  std::vector<SyntheticImage> images;
  Mat3 C_EK_true;
};

// n_images exposures of an along-track pass, markers on a square of `side` m
// around a point `cross_track` m off the ground track.
inline SyntheticScene make_scene(const Vec3& theta_true, int n_images = 12, double cross_track = 50e3,
                                 double side = 5e3, int n_markers = 2) {
  SyntheticScene s;
  s.camera.focal_length_m = 6.0;
  s.camera.half_width_x_m = 0.1;
  s.camera.half_width_y_m = 0.1;
  s.C_EK_true = rot_exp(theta_true);
  // Ground track along +y at x = 0 on a sphere; markers near (cross_track, 0).
  const double lat0 = 0.7;
  auto ground = [&](double east, double north) {
    const double lon = east / (kEarthRadius * std::cos(lat0));
    const double lat = lat0 + north / kEarthRadius;
    return Vec3(kEarthRadius * std::cos(lat) * std::cos(lon), kEarthRadius * std::cos(lat) * std::sin(lon),
                kEarthRadius * std::sin(lat));
  };
  if (n_markers == 2) {
    s.markers = {ground(cross_track - side / 2, -side / 2), ground(cross_track + side / 2, side / 2)};
  } else {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        s.markers.push_back(ground(cross_track - side / 2 + c * side / 3, -side / 2 + r * side / 3));
  }
  const Vec3 target = 0.5 * (s.markers.front() + s.markers.back());
  const double rs = kEarthRadius + kAltitude;
  for (int i = 0; i < n_images; ++i) {
    const double north = (i - (n_images - 1) / 2.0) * 7.0 * 6.8e3;  // ~7 s steps at ground speed
    const double lat = lat0 + north / kEarthRadius;
    const Vec3 R(rs * std::cos(lat), 0.0, rs * std::sin(lat));
    const Vec3 along(-std::sin(lat), 0.0, std::cos(lat));
    const double yaw = (i < n_images / 2 ? 1.0 : -1.0) * 12.0 * kRadPerDeg;
    const Mat3 C_JK = camera_attitude(R, target, along, yaw);
    s.images.push_back({C_JK * s.C_EK_true.transpose(), R});
  }
  return s;
}

// Noise-free centroid of marker m in image i (true camera).
inline Vec2 centroid(const SyntheticScene& s, int i, int m) {
  const Vec3 e_J = (s.images[i].R_J - s.markers[m]).normalized();
  const Vec3 e_K = s.C_EK_true.transpose() * s.images[i].C_JE.transpose() * e_J;
  return Vec2(s.camera.focal_length_m * e_K.x() / e_K.z(), s.camera.focal_length_m * e_K.y() / e_K.z());
}

inline MarkerObservation observation(const SyntheticScene& s, int i, int m) {
  const Vec2 p = centroid(s, i, m);
  return MarkerObservation{s.images[i].C_JE, s.images[i].R_J, s.markers[m], p.x(), p.y()};
}

}  // namespace calib::synth
