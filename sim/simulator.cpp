#include "calib/sim/simulator.hpp"

#include <algorithm>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "calib/core/rotations.hpp"
#include "calib/sim/area.hpp"
#include "calib/sim/earth.hpp"
#include "calib/sim/guidance.hpp"
#include "calib/sim/random.hpp"
#include "calib/sim/sensors.hpp"

namespace calib::sim {

namespace {

ScenarioConfig validated(ScenarioConfig cfg) {
  cfg.validate();
  return cfg;
}

// Stream of one purpose within one area (and one tracker).
Rng stream(std::uint64_t purpose_seed, int area_index, int sub = 0) {
  return Rng::for_variant(purpose_seed, static_cast<std::uint64_t>(area_index) * 256u +
                                            static_cast<std::uint64_t>(sub));
}

}  // namespace

Simulator::Simulator(ScenarioConfig cfg)
    : cfg_(validated(std::move(cfg))),
      orbit_(cfg_.orbit, j2_pole(cfg_.eop, cfg_.orbit.pole), required_orbit_span(cfg_)) {
  for (std::size_t i = 0; i < cfg_.areas.size(); ++i) {
    const Area area = place_area(cfg_.areas[i], static_cast<int>(i) + 1, cfg_.markers, cfg_.orbit,
                                 orbit_, cfg_.eop);
    passes_.push_back(build_pass(area, cfg_, orbit_));
  }
  // Two passes sampling the same instants would give the trackers two attitudes at once.
  for (std::size_t i = 0; i < passes_.size(); ++i) {
    for (std::size_t j = i + 1; j < passes_.size(); ++j) {
      const auto& a = passes_[i].tracker;
      const auto& b = passes_[j].tracker;
      const bool disjoint = a.back().t_s < b.front().t_s || b.back().t_s < a.front().t_s;
      if (!disjoint) {
        throw std::invalid_argument("areas '" + passes_[i].area.name + "' and '" +
                                    passes_[j].area.name + "' are imaged at overlapping times");
      }
    }
  }
}

const PassGeometry& Simulator::pass(const std::string& area_name) const {
  for (const PassGeometry& p : passes_) {
    if (p.area.name == area_name) return p;
  }
  throw std::out_of_range("Simulator::pass: no area named '" + area_name + "'");
}

VariantData Simulator::start_variant(std::uint64_t seed, std::uint64_t k, bool referencing,
                                     PassSeeds& calib_seeds, PassSeeds& ref_seeds,
                                     std::uint64_t& catalogue_seed) const {
  // Fixed order of the root's draws: never reorder (it would change every result).
  // The ninth output is the faults' (sim/faults.cpp, kSimulatorRootDraws).
  Rng root = Rng::for_variant(seed, k);
  const std::uint64_t theta_seed = root.next_u64();
  const std::uint64_t focal_seed = root.next_u64();
  catalogue_seed = root.next_u64();
  calib_seeds = {root.next_u64(), root.next_u64(), root.next_u64(), root.next_u64()};
  Rng ref_root(root.next_u64());
  ref_seeds = {ref_root.next_u64(), ref_root.next_u64(), ref_root.next_u64(), ref_root.next_u64()};

  VariantData v;
  v.seed = seed;
  v.k = k;
  v.referencing = referencing;
  v.eop = cfg_.eop;
  v.n_trackers = cfg_.star_tracker.count;
  v.C_EK_model = rot_exp(cfg_.camera.C_EK_model_rotation);

  Rng theta_rng(theta_seed);
  const double s = cfg_.misalignment.sigma_theta_rad;
  const double t1 = theta_rng.normal(s), t2 = theta_rng.normal(s), t3 = theta_rng.normal(s);
  v.truth.theta = Vec3(t1, t2, t3);
  v.truth.C_EK = rot_exp(v.truth.theta) * v.C_EK_model;
  if (cfg_.misalignment.motion.enabled()) {
    // The walk's draws follow theta0's on the same stream: nothing else moves.
    v.truth.moving = true;
    v.truth.motion = MisalignmentMotion(cfg_.misalignment.motion, motion_period_s(cfg_), v.truth.theta,
                                        required_orbit_span(cfg_), theta_rng);
  }

  Rng focal_rng(focal_seed);
  v.truth.focal_length_m = cfg_.camera.focal_length_m;
  v.truth.focal_length_model_m =
      cfg_.camera.focal_length_m * (1.0 + focal_rng.normal(cfg_.camera.focal_length_rel_sigma));
  v.camera_model = CameraModel{v.truth.focal_length_model_m, cfg_.camera.half_width_x_m,
                               cfg_.camera.half_width_y_m};
  return v;
}

VariantData Simulator::run_variant(std::uint64_t seed, std::uint64_t k) const {
  PassSeeds calib_seeds{}, ref_seeds{};
  std::uint64_t catalogue_seed = 0;
  VariantData v = start_variant(seed, k, false, calib_seeds, ref_seeds, catalogue_seed);
  for (const PassGeometry& p : passes_) {
    simulate_pass(p, calib_seeds, v);
    for (int kk : cfg_.markers.for_calibration) {
      v.calibration_marker_ids.push_back(static_cast<std::uint32_t>(100 * p.area.index + kk));
    }
    if (!cfg_.catalogue.enabled) continue;
    Rng rng = stream(catalogue_seed, p.area.index);
    for (int kk : cfg_.catalogue.markers) {
      const Marker& m = p.area.markers[static_cast<std::size_t>(kk - 1)];
      v.catalogue.push_back({m.id, catalogue_position(m.r_J, cfg_.catalogue.sigma_per_axis_m, rng)});
    }
  }
  sort_outputs(v);
  return v;
}

VariantData Simulator::run_referencing_pass(std::uint64_t seed, std::uint64_t k) const {
  PassSeeds calib_seeds{}, ref_seeds{};
  std::uint64_t catalogue_seed = 0;
  VariantData v = start_variant(seed, k, true, calib_seeds, ref_seeds, catalogue_seed);
  const PassGeometry& p = pass(cfg_.referencing.area);
  simulate_pass(p, ref_seeds, v);
  v.referencing_object_id = static_cast<std::uint32_t>(100 * p.area.index + cfg_.referencing.object);
  for (int kk : cfg_.markers.for_calibration) {
    v.calibration_marker_ids.push_back(static_cast<std::uint32_t>(100 * p.area.index + kk));
  }
  sort_outputs(v);
  return v;
}

namespace {

// Aim points: nominal midpoint plus N(0, sigma) along and across the track.
std::vector<Vec3> aim_points(const PassGeometry& p, double pointing_sigma_m, Rng rng) {
  std::vector<Vec3> aims;
  for (std::size_t i = 0; i < p.exposure_t.size(); ++i) {
    const double d_along = rng.normal(pointing_sigma_m);
    const double d_right = rng.normal(pointing_sigma_m);
    aims.push_back(p.area.aim_J + d_along * p.area.along_J + d_right * p.area.right_J);
  }
  return aims;
}

// C_JK commanded at a sample of the pass.
Mat3 attitude_at(const PointingSchedule& schedule, const EarthFixedState& s) {
  const PointingSchedule::Command c = schedule.at(s.t_s);
  return camera_attitude(s.R_J, s.V_J, c.aim_J, c.yaw_rad);
}

// The truth of exposure i of the pass.
ExposureTruth exposure_truth(const PassGeometry& p, std::size_t i, const Mat3& C_JK, const Mat3& C_KE,
                             const Vec3& aim_J, const Vec3& theta) {
  const EarthFixedState& s = p.exposures[i];
  const int number = static_cast<int>(i) + 1;
  ExposureTruth e;
  e.image_id = static_cast<std::uint32_t>(100 * p.area.index + number);
  e.area_index = p.area.index;
  e.image_number = number;
  e.t_s = s.t_s;
  e.yaw_rad = p.yaw_rad[i];
  e.C_JK = C_JK;
  e.C_JE = e.C_JK * C_KE;
  e.C_JI = s.C_JI;
  e.R_J = s.R_J;
  e.V_J = s.V_J;
  e.aim_J = aim_J;
  e.off_nadir_rad = off_nadir_angle(s.R_J, aim_J);
  e.theta = theta;
  return e;
}

// The reported markers' centroids in one exposure (`reported`: ascending marker numbers), through the true camera.
void image_markers(const CameraConfig& cam, const std::vector<int>& reported, const Area& area, const ExposureTruth& e,
                   Rng& rng, VariantData& v) {
  const CameraModel true_camera{cam.focal_length_m, cam.half_width_x_m, cam.half_width_y_m};
  for (int kk : reported) {
    const Marker& m = area.markers[static_cast<std::size_t>(kk - 1)];
    const auto c = camera_centroid(true_camera, e.C_JK, e.R_J, m.r_J, cam.reading_error_halfwidth_m, rng);
    if (c) {
      v.centroids.push_back({e.image_id, m.id, e.t_s, c->x(), c->y()});
      ++v.summary.centroids_reported;
    } else {
      v.summary.off_detector.emplace_back(e.image_id, m.id);
      ++v.summary.centroids_off_detector;
    }
  }
}

}  // namespace

void Simulator::simulate_pass(const PassGeometry& p, const PassSeeds& seeds, VariantData& v) const {
  const int a = p.area.index;
  const Mat3 C_KE_constant = v.truth.C_EK.transpose();
  // C_KE at time t: the constant truth unless theta moves (then rot_exp(theta(t)) C*_EK).
  const auto C_KE_at = [&](double t) -> Mat3 {
    if (!v.truth.moving) return C_KE_constant;
    return (rot_exp(v.truth.motion.theta(t)) * v.C_EK_model).transpose();
  };
  const auto theta_at = [&](double t) { return v.truth.moving ? v.truth.motion.theta(t) : v.truth.theta; };
  const std::vector<Vec3> aims = aim_points(p, cfg_.imaging.pointing_sigma_m, stream(seeds.pointing, a));
  const PointingSchedule schedule(p.exposure_t, aims, p.yaw_rad);

  // Star trackers: one stream per tracker so tracker j's noise does not depend on the count.
  std::vector<Rng> trackers;
  for (int j = 0; j < cfg_.star_tracker.count; ++j) trackers.push_back(stream(seeds.tracker, a, j));
  for (const EarthFixedState& s : p.tracker) {
    const Mat3 C_IE = s.C_JI.transpose() * attitude_at(schedule, s) * C_KE_at(s.t_s);
    for (int j = 0; j < cfg_.star_tracker.count; ++j) {
      v.star_tracker.push_back({s.t_s,
                                star_tracker_quaternion(C_IE, cfg_.star_tracker.sigma_rad, trackers[j]),
                                static_cast<std::uint8_t>(j)});
    }
  }

  Rng gps = stream(seeds.gps, a);
  for (const EarthFixedState& s : p.gps) {
    v.gps.push_back(gps_fix(s.t_s, s.R_J, s.V_J, cfg_.gps.position_sigma_m,
                            cfg_.gps.velocity_sigma_m_per_s, gps));
  }

  std::vector<int> reported = cfg_.markers.reported;
  std::sort(reported.begin(), reported.end());
  Rng camera = stream(seeds.camera, a);
  for (std::size_t i = 0; i < p.exposure_t.size(); ++i) {
    const double t = p.exposures[i].t_s;
    const ExposureTruth e =
        exposure_truth(p, i, attitude_at(schedule, p.exposures[i]), C_KE_at(t), aims[i], theta_at(t));
    image_markers(cfg_.camera, reported, p.area, e, camera, v);
    v.truth.exposures.push_back(e);
  }
  for (const Marker& m : p.area.markers) {
    v.truth.markers.push_back({m.id, a, m.k, m.col, m.row, m.r_J});
  }
}

void Simulator::sort_outputs(VariantData& v) {
  std::stable_sort(v.star_tracker.begin(), v.star_tracker.end(), [](const auto& x, const auto& y) {
    return std::tie(x.t_s, x.tracker_id) < std::tie(y.t_s, y.tracker_id);
  });
  std::stable_sort(v.gps.begin(), v.gps.end(),
                   [](const auto& x, const auto& y) { return x.t_s < y.t_s; });
  std::stable_sort(v.centroids.begin(), v.centroids.end(), [](const auto& x, const auto& y) {
    return std::tie(x.t_exposure_s, x.image_id, x.marker_id) <
           std::tie(y.t_exposure_s, y.image_id, y.marker_id);
  });
  std::stable_sort(v.catalogue.begin(), v.catalogue.end(),
                   [](const auto& x, const auto& y) { return x.marker_id < y.marker_id; });
  std::stable_sort(v.truth.exposures.begin(), v.truth.exposures.end(),
                   [](const auto& x, const auto& y) { return x.t_s < y.t_s; });
  std::stable_sort(v.truth.markers.begin(), v.truth.markers.end(),
                   [](const auto& x, const auto& y) { return x.marker_id < y.marker_id; });
}

}  // namespace calib::sim
