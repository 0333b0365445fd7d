#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <thread>
#include <vector>

#include "calib/core/camera.hpp"
#include "calib/core/measurement.hpp"
#include "calib/core/rotations.hpp"
#include "calib/sim/earth.hpp"
#include "calib/sim/simulator.hpp"

using namespace calib;
using namespace calib::sim;

namespace {

const Simulator& table3() {
  static const Simulator s{ScenarioConfig{}};
  return s;
}

ScenarioConfig unknown_marker_config() {
  ScenarioConfig c;
  c.imaging.yaw_rad = 12.0 * kRadPerDeg;
  c.imaging.pointing_sigma_m = 1200.0;
  c.catalogue.enabled = false;
  return c;
}

const StarTrackerSample& tracker_at(const VariantData& v, double t, int id = 0) {
  const auto it = std::find_if(v.star_tracker.begin(), v.star_tracker.end(),
                               [&](const auto& s) { return s.t_s == t && s.tracker_id == id; });
  EXPECT_NE(it, v.star_tracker.end()) << "no tracker sample at " << t;
  return *it;
}

const GpsFix& gps_at(const VariantData& v, double t) {
  const auto it = std::find_if(v.gps.begin(), v.gps.end(), [&](const auto& s) { return s.t_s == t; });
  EXPECT_NE(it, v.gps.end()) << "no GPS fix at " << t;
  return *it;
}

std::map<std::uint32_t, Vec3> marker_positions(const VariantData& v) {
  std::map<std::uint32_t, Vec3> m;
  for (const MarkerTruth& t : v.truth.markers) m[t.marker_id] = t.r_J;
  return m;
}

// Worst angle between a centroid's line of sight rotated into J by the star
// tracker's C_JE (from the sample at the exposure time) and the true C_EK, and
// the direction from the marker to the GPS position.
double worst_line_of_sight_error(const VariantData& v) {
  const auto markers = marker_positions(v);
  const CameraModel true_camera{v.truth.focal_length_m, v.camera_model.half_width_x_m,
                                v.camera_model.half_width_y_m};
  double worst = 0.0;
  for (const MarkerCentroid& c : v.centroids) {
    const Mat3 C_IE = dcm_from_quaternion(tracker_at(v, c.t_exposure_s).q_IE).value;
    const Mat3 C_JE = itrs_from_gcrs(v.eop, c.t_exposure_s) * C_IE;
    const Result<Vec3> e_K = line_of_sight(true_camera, c.x_m, c.y_m);
    EXPECT_TRUE(e_K.ok());
    const Vec3 e_J = C_JE * v.truth.C_EK * e_K.value;
    const Vec3 want = direction_to_spacecraft(gps_at(v, c.t_exposure_s).R_J, markers.at(c.marker_id)).value;
    worst = std::max(worst, std::atan2(e_J.cross(want).norm(), e_J.dot(want)));
  }
  return worst;
}

}  // namespace

TEST(Simulator, NoiseFreeCentroidsPointAtTheSpacecraft) {
  const Simulator sim(noise_free(ScenarioConfig{}));
  const VariantData v = sim.run_variant(1, 0);
  EXPECT_EQ(v.truth.theta, Vec3::Zero());
  EXPECT_EQ(v.camera_model.focal_length_m, v.truth.focal_length_m);
  EXPECT_EQ(v.centroids.size(), 3u * 12u * 16u);
  EXPECT_LT(worst_line_of_sight_error(v), 1e-12);
}

TEST(Simulator, NoiseFreeSensorsWithAMisalignmentPointAtTheSpacecraft) {
  // theta of 1 deg, every sensor exact: the true C_EK closes the loop.
  ScenarioConfig cfg = noise_free(unknown_marker_config());
  cfg.misalignment.sigma_theta_rad = 1.0 * kRadPerDeg;
  const Simulator sim(cfg);
  const VariantData v = sim.run_variant(5, 3);
  EXPECT_GT(v.truth.theta.norm(), 0.1 * kRadPerDeg);
  EXPECT_LT(rotation_difference(v.truth.C_EK, rot_exp(v.truth.theta)).norm(), 1e-15);
  EXPECT_EQ(v.summary.centroids_off_detector, 0u);
  EXPECT_LT(worst_line_of_sight_error(v), 1e-12);
  // And the truth record agrees with the tracker and GPS samples at each exposure.
  for (const ExposureTruth& e : v.truth.exposures) {
    const Mat3 C_JE = e.C_JI * dcm_from_quaternion(tracker_at(v, e.t_s).q_IE).value;
    EXPECT_LT(rotation_difference(C_JE, e.C_JE).norm(), 1e-14);
    EXPECT_LT(rotation_difference(e.C_JK, e.C_JE * v.truth.C_EK).norm(), 1e-14);
    EXPECT_EQ(gps_at(v, e.t_s).R_J, e.R_J);
  }
}

TEST(Simulator, ExposuresFallOnTheSensorGridsWithMargins) {
  const VariantData v = table3().run_variant(0);
  for (const PassGeometry& p : table3().passes()) {
    EXPECT_TRUE(p.exposures_on_tracker_grid);
    EXPECT_TRUE(p.exposures_on_gps_grid);
    EXPECT_EQ(p.exposure_t.size(), 12u);
    EXPECT_DOUBLE_EQ(p.exposure_t[6] - p.exposure_t[5], 25.0);
    EXPECT_DOUBLE_EQ(p.exposure_t[1] - p.exposure_t[0], 7.0);
    EXPECT_NEAR(0.5 * (p.exposure_t.front() + p.exposure_t.back()), p.area.t_closest_s, 0.25);
    EXPECT_EQ(p.tracker.front().t_s, p.exposure_t.front() - 5.0);
    EXPECT_EQ(p.tracker.back().t_s, p.exposure_t.back() + 5.0);
    EXPECT_EQ(p.gps.front().t_s, p.exposure_t.front() - 5.0);
    EXPECT_EQ(p.gps.back().t_s, p.exposure_t.back() + 5.0);
    EXPECT_EQ(p.tracker.size(), 105u * 4u + 1u);
  }
  EXPECT_EQ(v.star_tracker.size(), 3u * 421u);
  EXPECT_EQ(v.gps.size(), 3u * 211u);
}

TEST(Simulator, OffNadirSweepIsAbout26Degrees) {
  const VariantData v = table3().run_variant(0);
  for (const ExposureTruth& e : v.truth.exposures) {
    if (e.area_index != 1) continue;
    // Forward-looking before closest approach, backward after.
    const double along = (e.aim_J - e.R_J).dot(e.V_J);
    EXPECT_EQ(along > 0.0, e.image_number <= 6) << e.image_id;
    if (e.image_number == 1 || e.image_number == 12) {
      EXPECT_NEAR(e.off_nadir_rad / kRadPerDeg, 26.0, 1.5) << e.image_id;
    } else {
      EXPECT_LT(e.off_nadir_rad / kRadPerDeg, 25.0) << e.image_id;
    }
  }
}

TEST(Simulator, YawScheduleAndPointing) {
  const Simulator sim(unknown_marker_config());
  const VariantData v = sim.run_variant(3, 1);
  double worst_miss = 0.0;
  for (const ExposureTruth& e : v.truth.exposures) {
    const double yaw = e.image_number <= 6 ? 12.0 * kRadPerDeg : -12.0 * kRadPerDeg;
    EXPECT_EQ(e.yaw_rad, yaw);
    // Yaw from the reference: camera x against V_J projected perpendicular to z_K.
    const Vec3 z = e.C_JK.col(2);
    const Vec3 x_ref = (e.V_J - e.V_J.dot(z) * z).normalized();
    const Vec3 x = e.C_JK.col(0);
    EXPECT_NEAR(std::atan2(x_ref.cross(x).dot(z), x_ref.dot(x)), yaw, 1e-12);
    // The true optical axis (-z_K) goes through the aim point.
    const Vec3 b = (e.aim_J - e.R_J).normalized();
    EXPECT_LT((b + z).norm(), 1e-12);
    const Area& area = sim.passes()[static_cast<std::size_t>(e.area_index - 1)].area;
    worst_miss = std::max(worst_miss, (e.aim_J - area.aim_J).norm());
  }
  EXPECT_GT(worst_miss, 500.0);    // 1200 m sigma per axis over 36 images
  EXPECT_LT(worst_miss, 6000.0);
}

TEST(Simulator, StarTrackerAndGpsNoiseStatistics) {
  ScenarioConfig cfg;
  cfg.star_tracker.count = 3;
  const Simulator sim(cfg);
  const VariantData v = sim.run_variant(11, 2);
  const VariantData exact = Simulator(noise_free(cfg)).run_variant(11, 2);
  ASSERT_EQ(v.star_tracker.size(), exact.star_tracker.size());
  // Per-axis residual in E. The attitude differs by theta between the two runs,
  // so compare each sample with the noise-free sample of a run with the same theta.
  ScenarioConfig same_theta = noise_free(cfg);
  same_theta.misalignment = cfg.misalignment;
  same_theta.imaging.pointing_sigma_m = cfg.imaging.pointing_sigma_m;
  const VariantData ref = Simulator(same_theta).run_variant(11, 2);
  Vec3 s2 = Vec3::Zero();
  for (std::size_t i = 0; i < v.star_tracker.size(); ++i) {
    ASSERT_EQ(v.star_tracker[i].t_s, ref.star_tracker[i].t_s);
    const Mat3 meas = dcm_from_quaternion(v.star_tracker[i].q_IE).value;
    const Mat3 truth = dcm_from_quaternion(ref.star_tracker[i].q_IE).value;
    const Vec3 eps = rot_log(truth.transpose() * meas);
    s2 += eps.cwiseProduct(eps);
  }
  const double n = static_cast<double>(v.star_tracker.size());
  const Vec3 sigma = (s2 / n).cwiseSqrt() / kRadPerArcsec;
  // n = 3789: the sample std is within 2.3 % at 2 sigma; 6 % at ~5 sigma.
  EXPECT_NEAR(sigma(0), 5.0, 0.3);
  EXPECT_NEAR(sigma(1), 5.0, 0.3);
  EXPECT_NEAR(sigma(2), 12.0, 0.72);
  double r2 = 0.0, v2 = 0.0;
  for (std::size_t i = 0; i < v.gps.size(); ++i) {
    r2 += (v.gps[i].R_J - exact.gps[i].R_J).squaredNorm();
    v2 += (v.gps[i].V_J - exact.gps[i].V_J).squaredNorm();
  }
  const double m = 3.0 * static_cast<double>(v.gps.size());  // 1899 per-axis draws
  EXPECT_NEAR(std::sqrt(r2 / m), 3.0, 3.0 * 0.08);
  EXPECT_NEAR(std::sqrt(v2 / m), 0.05, 0.05 * 0.08);
}

TEST(Simulator, CentroidReadingErrorIsUniform9Microns) {
  ScenarioConfig cfg = noise_free(ScenarioConfig{});
  const VariantData exact = Simulator(cfg).run_variant(4, 4);
  cfg.camera.reading_error_halfwidth_m = 9e-6;
  const VariantData v = Simulator(cfg).run_variant(4, 4);
  ASSERT_EQ(v.centroids.size(), exact.centroids.size());
  double s2 = 0.0, worst = 0.0;
  for (std::size_t i = 0; i < v.centroids.size(); ++i) {
    ASSERT_EQ(v.centroids[i].marker_id, exact.centroids[i].marker_id);
    for (double d : {v.centroids[i].x_m - exact.centroids[i].x_m, v.centroids[i].y_m - exact.centroids[i].y_m}) {
      s2 += d * d;
      worst = std::max(worst, std::abs(d));
    }
  }
  EXPECT_LE(worst, 9e-6 + 1e-15);
  const double rms = std::sqrt(s2 / (2.0 * static_cast<double>(v.centroids.size())));
  EXPECT_NEAR(rms, 9e-6 / std::sqrt(3.0), 0.05 * 9e-6 / std::sqrt(3.0));
}

TEST(Simulator, VariantsDoNotDependOnOrderOrThreads) {
  const Simulator& sim = table3();
  const int n = 8;
  std::vector<VariantData> forward;
  for (int k = 0; k < n; ++k) forward.push_back(sim.run_variant(99, static_cast<std::uint64_t>(k)));
  std::vector<VariantData> threaded(n);
  std::vector<std::thread> pool;
  for (int w = 0; w < 4; ++w) {
    pool.emplace_back([&, w] {
      for (int k = n - 1 - w; k >= 0; k -= 4) threaded[static_cast<std::size_t>(k)] = sim.run_variant(99, static_cast<std::uint64_t>(k));
    });
  }
  for (std::thread& t : pool) t.join();
  for (int k = 0; k < n; ++k) {
    const VariantData& a = forward[static_cast<std::size_t>(k)];
    const VariantData& b = threaded[static_cast<std::size_t>(k)];
    EXPECT_EQ(a.truth.theta, b.truth.theta);
    ASSERT_EQ(a.star_tracker.size(), b.star_tracker.size());
    for (std::size_t i = 0; i < a.star_tracker.size(); ++i) {
      EXPECT_EQ(a.star_tracker[i].q_IE.coeffs(), b.star_tracker[i].q_IE.coeffs());
    }
    ASSERT_EQ(a.centroids.size(), b.centroids.size());
    for (std::size_t i = 0; i < a.centroids.size(); ++i) {
      EXPECT_EQ(a.centroids[i].x_m, b.centroids[i].x_m);
      EXPECT_EQ(a.centroids[i].y_m, b.centroids[i].y_m);
    }
    ASSERT_EQ(a.gps.size(), b.gps.size());
    for (std::size_t i = 0; i < a.gps.size(); ++i) EXPECT_EQ(a.gps[i].R_J, b.gps[i].R_J);
  }
  EXPECT_NE(forward[0].truth.theta, forward[1].truth.theta);
}

TEST(Simulator, OutputsAreSortedAndIdsFollowTheScheme) {
  ScenarioConfig cfg;
  cfg.star_tracker.count = 3;
  const VariantData v = Simulator(cfg).run_variant(0);
  for (std::size_t i = 1; i < v.star_tracker.size(); ++i) {
    const auto& a = v.star_tracker[i - 1];
    const auto& b = v.star_tracker[i];
    EXPECT_TRUE(a.t_s < b.t_s || (a.t_s == b.t_s && a.tracker_id < b.tracker_id));
  }
  for (std::size_t i = 1; i < v.gps.size(); ++i) EXPECT_LT(v.gps[i - 1].t_s, v.gps[i].t_s);
  for (std::size_t i = 1; i < v.centroids.size(); ++i) {
    const auto& a = v.centroids[i - 1];
    const auto& b = v.centroids[i];
    EXPECT_TRUE(a.t_exposure_s < b.t_exposure_s ||
                (a.t_exposure_s == b.t_exposure_s && a.marker_id < b.marker_id));
  }
  for (const MarkerCentroid& c : v.centroids) {
    EXPECT_EQ(c.image_id / 100, c.marker_id / 100);
    EXPECT_GE(c.image_id % 100, 1u);
    EXPECT_LE(c.image_id % 100, 12u);
  }
  const std::vector<std::uint32_t> ids{101, 116, 201, 216, 301, 316};
  ASSERT_EQ(v.catalogue.size(), ids.size());
  for (std::size_t i = 0; i < ids.size(); ++i) EXPECT_EQ(v.catalogue[i].marker_id, ids[i]);
  EXPECT_EQ(v.calibration_marker_ids, ids);
  EXPECT_EQ(v.truth.markers.size(), 48u);
  EXPECT_EQ(v.truth.exposures.size(), 36u);
  EXPECT_EQ(v.n_trackers, 3);
}

TEST(Simulator, CatalogueErrorIsOneMetreRms3D) {
  const Simulator& sim = table3();
  double s2 = 0.0;
  int n = 0;
  for (std::uint64_t k = 0; k < 200; ++k) {
    const VariantData v = sim.run_variant(7, k);
    const auto truth = marker_positions(v);
    for (const CatalogueEntry& c : v.catalogue) {
      s2 += (c.r_J - truth.at(c.marker_id)).squaredNorm();
      ++n;
    }
  }
  EXPECT_NEAR(std::sqrt(s2 / n), 1.0, 0.05);  // 3600 per-axis draws: ~1.2 % std of the estimate
}

TEST(Simulator, MisalignmentAndFocalLengthStatistics) {
  const Simulator& sim = table3();
  Vec3 s2 = Vec3::Zero();
  double f2 = 0.0;
  const int n = 400;
  for (int k = 0; k < n; ++k) {
    const VariantData v = sim.run_variant(123, static_cast<std::uint64_t>(k));
    s2 += v.truth.theta.cwiseProduct(v.truth.theta);
    const double df = v.camera_model.focal_length_m / v.truth.focal_length_m - 1.0;
    f2 += df * df;
  }
  const Vec3 sigma = (s2 / n).cwiseSqrt() / kRadPerArcmin;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(sigma(i), 10.0, 10.0 * 4.0 / std::sqrt(2.0 * n));
  EXPECT_NEAR(std::sqrt(f2 / n), 0.0025, 0.0025 * 4.0 / std::sqrt(2.0 * n));
}

TEST(Simulator, TrackerCountKeepsCommonRandomNumbers) {
  ScenarioConfig one, three;
  three.star_tracker.count = 3;
  const VariantData a = Simulator(one).run_variant(5, 9);
  const VariantData b = Simulator(three).run_variant(5, 9);
  EXPECT_EQ(a.truth.theta, b.truth.theta);
  EXPECT_EQ(a.camera_model.focal_length_m, b.camera_model.focal_length_m);
  ASSERT_EQ(3 * a.star_tracker.size(), b.star_tracker.size());
  for (std::size_t i = 0; i < a.star_tracker.size(); ++i) {
    EXPECT_EQ(a.star_tracker[i].q_IE.coeffs(), b.star_tracker[3 * i].q_IE.coeffs());
    EXPECT_NE(b.star_tracker[3 * i].q_IE.coeffs(), b.star_tracker[3 * i + 1].q_IE.coeffs());
  }
  ASSERT_EQ(a.centroids.size(), b.centroids.size());
  for (std::size_t i = 0; i < a.centroids.size(); ++i) EXPECT_EQ(a.centroids[i].x_m, b.centroids[i].x_m);
}

TEST(Simulator, ReferencingPassSharesThetaWithFreshNoise) {
  const Simulator& sim = table3();
  const VariantData cal = sim.run_variant(8, 6);
  const VariantData ref = sim.run_referencing_pass(8, 6);
  EXPECT_TRUE(ref.referencing);
  EXPECT_EQ(ref.truth.theta, cal.truth.theta);
  EXPECT_EQ(ref.camera_model.focal_length_m, cal.camera_model.focal_length_m);
  EXPECT_EQ(ref.referencing_object_id, 207u);
  EXPECT_TRUE(ref.catalogue.empty());
  ASSERT_EQ(ref.truth.exposures.size(), 12u);
  ASSERT_EQ(ref.centroids.size(), 12u * 16u);
  EXPECT_EQ(ref.truth.markers.size(), 16u);
  const auto ref_markers = marker_positions(ref);
  EXPECT_EQ(ref_markers.at(207), marker_positions(cal).at(207));
  // Same geometry, different draws.
  const auto first_b = std::find_if(cal.centroids.begin(), cal.centroids.end(),
                                    [](const auto& c) { return c.image_id == 201; });
  ASSERT_NE(first_b, cal.centroids.end());
  EXPECT_EQ(ref.centroids.front().image_id, 201u);
  EXPECT_EQ(ref.centroids.front().t_exposure_s, first_b->t_exposure_s);
  EXPECT_NE(ref.centroids.front().x_m, first_b->x_m);
  EXPECT_NE(ref.truth.exposures.front().aim_J, cal.truth.exposures[12].aim_J);
}

TEST(Simulator, OffDetectorMarkersAreCountedNotDropped) {
  ScenarioConfig cfg;
  cfg.camera.half_width_x_m = 0.012;  // narrower than the along-track extent of the grid
  const VariantData v = Simulator(cfg).run_variant(0);
  EXPECT_GT(v.summary.centroids_off_detector, 0u);
  EXPECT_EQ(v.summary.centroids_reported + v.summary.centroids_off_detector, 3u * 12u * 16u);
  EXPECT_EQ(v.summary.centroids_reported, v.centroids.size());
  EXPECT_EQ(v.summary.off_detector.size(), v.summary.centroids_off_detector);
  for (const MarkerCentroid& c : v.centroids) EXPECT_LE(std::abs(c.x_m), 0.012);
}

TEST(Simulator, RejectsInvalidConfiguration) {
  ScenarioConfig cfg;
  cfg.areas[2].revolution = 1;  // B and C on the same pass
  cfg.areas[2].arg_latitude_rad = cfg.areas[1].arg_latitude_rad;
  EXPECT_THROW(Simulator{cfg}, std::invalid_argument);
  ScenarioConfig bad;
  bad.star_tracker.count = 0;
  try {
    Simulator s{bad};
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("star_tracker.count"), std::string::npos);
  }
}
