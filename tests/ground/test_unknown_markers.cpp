// Unknown markers: rows (4), (5), lsq_once, the paper's observer, bundle
// adjustment, its bound and geo-referencing on simulated data (table1 scenario).
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "calib/core/rotations.hpp"
#include "calib/core/scoring.hpp"
#include "calib/ground/bundle_adjustment.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/georeference.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/ground/unknown_experiment.hpp"
#include "calib/ground/unknown_markers.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/simulator.hpp"

using namespace calib;
using namespace calib::ground;

namespace {

sim::ScenarioConfig table1() { return sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/table1.toml"); }

sim::ScenarioConfig noise_free_table1(double sigma_theta_rad) {
  sim::ScenarioConfig cfg = sim::noise_free(table1());
  cfg.misalignment.sigma_theta_rad = sigma_theta_rad;
  return cfg;
}

std::map<std::uint32_t, Vec3> true_positions(const sim::VariantData& v) {
  std::map<std::uint32_t, Vec3> out;
  for (const auto& m : v.truth.markers) out[m.marker_id] = m.r_J;
  return out;
}

}  // namespace

TEST(UnknownMarkers, PaperPairingRule) {
  const PairingRule r = PairingRule::paper(12);
  ASSERT_EQ(r.coplanarity.size(), 6u);
  ASSERT_EQ(r.tie_point.size(), 6u);
  for (int i = 1; i <= 6; ++i) {
    EXPECT_EQ(r.coplanarity[static_cast<std::size_t>(i - 1)], std::make_pair(i, 13 - i));
    const std::array<int, 4> expected{i, i + 6, i, 13 - i};
    EXPECT_EQ(r.tie_point[static_cast<std::size_t>(i - 1)], expected);
  }
  EXPECT_THROW(PairingRule::paper(11), std::invalid_argument);
}

TEST(UnknownMarkers, RowsVanishAtTheTrueAlignment) {
  const sim::ScenarioConfig cfg = noise_free_table1(10.0 * kRadPerArcmin);
  const sim::Simulator simulator(cfg);
  const sim::VariantData v = simulator.run_variant(11, 0);
  const CalibrationData d = assemble(v);
  ASSERT_EQ(v.calibration_marker_ids.size(), 6u);  // markers 1 and 16 of three areas

  const UnknownRowSet at_truth = unknown_marker_rows(d, v.calibration_marker_ids, v.truth.C_EK);
  // Per area and marker: 6 rows of (5) and 6 x 3 rows of (4).
  EXPECT_EQ(at_truth.rows.size(), 3u * 2u * (6u + 18u));
  EXPECT_EQ(at_truth.skipped, 0u);
  for (const auto& r : at_truth.rows) EXPECT_LT(std::abs(r.z), 1e-10) << r.marker_id;

  // Order: within an area all (5) before any (4); areas ascending.
  for (std::size_t k = 1; k < at_truth.rows.size(); ++k) {
    const auto& a = at_truth.rows[k - 1];
    const auto& b = at_truth.rows[k];
    EXPECT_LE(a.area_index, b.area_index);
    if (a.area_index == b.area_index) {
      EXPECT_FALSE(a.kind == UnknownRowKind::kTiePoint && b.kind == UnknownRowKind::kCoplanarity);
    }
  }

  // At the model they do not vanish, and z = h^T theta to first order in theta.
  const UnknownRowSet at_model = unknown_marker_rows(d, v.calibration_marker_ids, d.C_EK_model);
  ASSERT_EQ(at_model.rows.size(), at_truth.rows.size());
  double max_z = 0.0;
  for (const auto& r : at_model.rows) {
    max_z = std::max(max_z, std::abs(r.z));
    // Second-order remainder: |theta|^2 ~ 1e-5 of the normalised (angle) rows.
    EXPECT_LT(std::abs(r.z - r.h.dot(v.truth.theta)), 1e-4) << r.marker_id;
  }
  EXPECT_GT(max_z, 1e-4);

  // Iterating the least squares of the rows (relinearised at the estimate)
  // converges on the truth: the rows are consistent with it.
  Mat3 C = d.C_EK_model;
  for (int it = 0; it < 4; ++it) {
    Mat3 N = Mat3::Zero();
    Vec3 b = Vec3::Zero();
    for (const auto& r : unknown_marker_rows(d, v.calibration_marker_ids, C).rows) {
      N += r.h * r.h.transpose();
      b += r.h * r.z;
    }
    C = orthonormalize(rot_exp(N.ldlt().solve(b)) * C);
  }
  EXPECT_LT(calibration_residual_arcsec(v.truth.C_EK, C).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(UnknownMarkers, NoiseFreeEstimatorsRecoverTheta) {
  const sim::ScenarioConfig cfg = noise_free_table1(10.0 * kRadPerArcmin);
  const sim::Simulator simulator(cfg);
  const SensorNoise noise = sensor_noise(cfg);
  for (std::uint64_t k = 0; k < 2; ++k) {
    const sim::VariantData v = simulator.run_variant(1, k);
    ASSERT_GT(v.truth.theta.norm(), 3.0 * kRadPerArcmin);
    const double size = v.truth.theta.norm() * kArcsecPerRad;
    const CalibrationData d = assemble(v);
    // Linearised once: the |theta|^2 error, a few percent of |theta| at 10'.
    const Vec3 e_lsq = calibration_residual_arcsec(v.truth.C_EK, unknown_lsq_once(d, v.calibration_marker_ids).C_EK);
    EXPECT_LT(e_lsq.cwiseAbs().maxCoeff(), 0.03 * size) << e_lsq.transpose();
    // The observer: alpha floored at the linearisation error (1e-6 rad) of these rows.
    PaperObserverTuning t;
    t.prior_sigma_rad = cfg.misalignment.sigma_theta_rad;
    t.alpha_floor = 1e-12;
    const Vec3 e_obs =
        calibration_residual_arcsec(v.truth.C_EK, unknown_paper_observer(d, v.calibration_marker_ids, noise, t).C_EK);
    EXPECT_LT(e_obs.cwiseAbs().maxCoeff(), 0.03 * size) << e_obs.transpose();
    // Bundle adjustment: exact.
    const BundleAdjustmentResult ba = bundle_adjust(d, v.calibration_marker_ids, noise);
    EXPECT_TRUE(ba.converged);
    EXPECT_LT(calibration_residual_arcsec(v.truth.C_EK, ba.C_EK).cwiseAbs().maxCoeff(), 1e-3);
    for (const auto& [id, r] : ba.markers) EXPECT_LT((r - true_positions(v).at(id)).norm(), 1e-3) << id;
  }
}

TEST(UnknownMarkers, ObserverAtASmallMisalignmentIsCloseToTheTruth) {
  // At 1 arcmin the linearisation error of the fixed-model rows is ~1e-7 rad,
  // and the observer recovers every axis, theta3 included, to an arcsec.
  const sim::ScenarioConfig cfg = noise_free_table1(1.0 * kRadPerArcmin);
  const sim::Simulator simulator(cfg);
  const sim::VariantData v = simulator.run_variant(1, 0);
  const CalibrationData d = assemble(v);
  PaperObserverTuning t;
  t.prior_sigma_rad = cfg.misalignment.sigma_theta_rad;
  t.alpha_floor = 1e-14;
  const UnknownMarkerEstimate obs = unknown_paper_observer(d, v.calibration_marker_ids, sensor_noise(cfg), t);
  const Vec3 e = calibration_residual_arcsec(v.truth.C_EK, obs.C_EK);
  EXPECT_LT(e.cwiseAbs().maxCoeff(), 1.0) << e.transpose();
}

TEST(UnknownMarkers, BoundIsTheBundleAdjustmentCovarianceAndMoreMarkersLowerIt) {
  sim::ScenarioConfig cfg = table1();
  const sim::Simulator simulator(cfg);
  const SensorNoise noise = sensor_noise(cfg);
  const sim::VariantData v = simulator.run_variant(cfg.seed, 3);
  const CalibrationData d = assemble(v);
  const CalibrationData truth = assemble_truth(v);
  const BundleAdjustmentResult ba = bundle_adjust(d, v.calibration_marker_ids, noise);
  ASSERT_TRUE(ba.converged);
  ASSERT_TRUE(ba.covariance_ok);
  const Mat3 bound = unknown_marker_bound(truth, v.calibration_marker_ids, true_positions(v), v.truth.C_EK, noise);
  for (int i = 0; i < 3; ++i) {
    // The same information matrix, at the estimate instead of the truth.
    EXPECT_GT(ba.covariance(i, i), 0.9 * bound(i, i)) << i;
    EXPECT_LT(ba.covariance(i, i), 1.1 * bound(i, i)) << i;
    // The error is of the size the covariance says (loosely: one variant).
    EXPECT_LT(std::abs(calibration_residual_arcsec(v.truth.C_EK, ba.C_EK)(i)), 5.0 * sigma_arcsec(bound)(i)) << i;
  }
  // Information only adds: all 16 markers bound theta at least as tightly.
  std::vector<std::uint32_t> all;
  for (const auto& m : v.truth.markers) all.push_back(m.marker_id);
  const Mat3 bound16 = unknown_marker_bound(truth, all, true_positions(v), v.truth.C_EK, noise);
  for (int i = 0; i < 3; ++i) EXPECT_LE(bound16(i, i), bound(i, i) * (1.0 + 1e-9)) << i;
  // theta3 (about the optical axis) is the weak axis.
  EXPECT_GT(bound(2, 2), 10.0 * bound(1, 1));
}

TEST(UnknownMarkers, RobustLossBoundsAGrossCentroidError) {
  sim::ScenarioConfig cfg = table1();
  const sim::Simulator simulator(cfg);
  const SensorNoise noise = sensor_noise(cfg);
  const sim::VariantData v = simulator.run_variant(cfg.seed, 5);
  const CalibrationData clean = assemble(v);
  CalibrationData bad = clean;
  // One sighting of a calibration marker misread by 0.5 mm (~100 sigma).
  bool done = false;
  for (auto& im : bad.images) {
    for (auto& s : im.sightings) {
      if (done || s.marker_id != v.calibration_marker_ids.front()) continue;
      s.x_m += 5e-4;
      s.e_K = line_of_sight(bad.camera, s.x_m, s.y_m).value;
      done = true;
    }
  }
  ASSERT_TRUE(done);
  const BundleAdjustmentResult ref = bundle_adjust(clean, v.calibration_marker_ids, noise);
  const BundleAdjustmentResult robust = bundle_adjust(bad, v.calibration_marker_ids, noise);
  BundleAdjustmentOptions plain;
  plain.robust = false;
  const BundleAdjustmentResult l2 = bundle_adjust(bad, v.calibration_marker_ids, noise, plain);
  const Vec3 d_robust = calibration_residual_arcsec(ref.C_EK, robust.C_EK);
  const Vec3 d_l2 = calibration_residual_arcsec(ref.C_EK, l2.C_EK);
  // Huber: the outlier pulls like a 3-sigma residual, well inside one sigma of
  // theta; plain least squares is dragged several sigmas (theta3 most).
  const Vec3 sigma = sigma_arcsec(ref.covariance);
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(d_robust(i)), sigma(i)) << i << ": " << d_robust.transpose();
  EXPECT_GT(d_l2.cwiseQuotient(sigma).cwiseAbs().maxCoeff(), 3.0) << d_l2.transpose();
}

TEST(UnknownMarkers, BundleAdjustmentIsBitIdenticalInOtherThreads) {
  // The Monte Carlo runs variants on worker threads: the result must not depend
  // on which thread (stack, heap arena) the problem was built in. (Parameter
  // blocks spread over stack and heap were ordered differently by Ceres in
  // concurrent threads: ~1e-4 arcsec differences, and other iteration counts.)
  sim::ScenarioConfig cfg = table1();
  const sim::Simulator simulator(cfg);
  const SensorNoise noise = sensor_noise(cfg);
  for (const std::uint64_t k : {2u, 5u}) {
    const sim::VariantData v = simulator.run_variant(cfg.seed, k);
    const CalibrationData d = assemble(v);
    const BundleAdjustmentResult here = bundle_adjust(d, v.calibration_marker_ids, noise);
    BundleAdjustmentResult there[3];
    const auto run = [&](int i) { there[i] = bundle_adjust(d, v.calibration_marker_ids, noise); };
    std::thread a(run, 0), b(run, 1);
    a.join();
    b.join();
    std::thread c(run, 2);
    c.join();
    for (const auto& x : there) {
      EXPECT_EQ(here.theta, x.theta) << k;
      EXPECT_EQ(here.covariance, x.covariance) << k;
      EXPECT_EQ(here.iterations, x.iterations) << k;
    }
  }
}

TEST(UnknownMarkers, GeoreferencingOfAreaBIsExactWithoutNoise) {
  const sim::ScenarioConfig cfg = noise_free_table1(10.0 * kRadPerArcmin);
  const sim::Simulator simulator(cfg);
  const sim::VariantData v = simulator.run_variant(2, 1);
  const BundleAdjustmentResult ba = bundle_adjust(assemble(v), v.calibration_marker_ids, sensor_noise(cfg));
  const sim::VariantData ref = simulator.run_referencing_pass(2, 1);
  EXPECT_EQ(ref.referencing_object_id, 207u);
  const CalibrationData d = assemble(ref);
  int located = 0;
  for (const auto& m : ref.truth.markers) {
    ASSERT_EQ(m.area_index, 2);
    const auto g = georeference(d, m.marker_id, ba.C_EK);
    ASSERT_TRUE(g.has_value()) << m.marker_id;
    EXPECT_LT((g->r_J - m.r_J).norm(), 1e-3) << m.marker_id;
    ++located;
  }
  EXPECT_EQ(located, 16);
}

TEST(UnknownMarkers, ExperimentProducesEveryRow) {
  ExperimentOptions opt;
  opt.runs = 3;
  opt.n_st = {1};
  opt.threads = 1;
  opt.referencing = true;
  opt.progress = false;
  const UnknownExperimentResult r = run_unknown_marker_experiment(table1(), opt);
  std::vector<std::string> names;
  for (const auto& row : r.table.calibration) names.push_back(row.method);
  const std::vector<std::string> expected{"lsq_once", "paper_observer", "bundle_adjustment", "bound", "ba_covariance"};
  EXPECT_EQ(names, expected);
  for (const auto& row : r.table.calibration) {
    EXPECT_EQ(row.n, 3) << row.method;
    EXPECT_EQ(row.units, "arcsec");
  }
  ASSERT_EQ(r.table.referencing.size(), 5u);
  for (const auto& row : r.table.referencing) EXPECT_EQ(row.units, "m");
  ASSERT_EQ(r.area_markers.size(), 4u);
  EXPECT_EQ(r.area_markers.front().n, 3 * 16);
  ASSERT_EQ(r.solvers.size(), 1u);
  EXPECT_EQ(r.solvers[0].method, "bundle_adjustment");
  EXPECT_EQ(r.solvers[0].converged, 3);
  // Known-marker scenarios are refused.
  EXPECT_THROW(run_unknown_marker_experiment(sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/table3.toml"), opt),
               std::invalid_argument);
}
