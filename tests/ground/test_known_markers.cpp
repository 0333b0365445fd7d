// Batch estimators, bound, onboard replay and Monte Carlo plumbing on simulated data.
#include <gtest/gtest.h>

#include <cmath>

#include "calib/core/rotations.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/experiment.hpp"
#include "calib/ground/georeference.hpp"
#include "calib/ground/known_marker_lsq.hpp"
#include "calib/ground/monte_carlo.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/random.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/simulator.hpp"

using namespace calib;
using namespace calib::ground;

namespace {

sim::ScenarioConfig scenario(const char* file) {
  return sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/" + file);
}

Vec3 error_arcsec(const Mat3& C_true, const Mat3& C_est) { return rotation_difference(C_true, C_est) * kArcsecPerRad; }

// A noise-free scenario keeps its geometry and a 1-deg theta.
sim::ScenarioConfig noise_free_with_theta(double sigma_rad) {
  sim::ScenarioConfig cfg = sim::noise_free(scenario("table5.toml"));
  cfg.misalignment.sigma_theta_rad = sigma_rad;
  return cfg;
}

}  // namespace

TEST(KnownMarkers, NoiseFreeEstimatorsRecoverTheta) {
  const sim::ScenarioConfig cfg = noise_free_with_theta(1.0 * kRadPerDeg);
  const sim::Simulator simulator(cfg);
  const sim::VariantData v = simulator.run_variant(7, 0);
  ASSERT_GT(v.truth.theta.norm(), 0.5 * kRadPerDeg);
  const CalibrationData d = assemble(v);
  ASSERT_EQ(d.sighting_count(), 3u * 12u * 16u);  // every marker reported
  EXPECT_TRUE(d.rejected.empty());
  // Iterated: exact. Linearised once: the |theta|^2 error the paper's Table 5 shows.
  const BatchEstimate it = lsq_iterated(d, sensor_noise(cfg));
  EXPECT_TRUE(it.converged);
  EXPECT_LT(error_arcsec(v.truth.C_EK, it.C_EK).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_GT(error_arcsec(v.truth.C_EK, lsq_once(d).C_EK).cwiseAbs().maxCoeff(), 1.0);
  // The flight task replayed in-process (sigmas zero: no nuisance states). A
  // noise-free specification has no innovation statistics (alpha is at its
  // 1e-24 floor), so the chi-square gate of the flight defaults is off here.
  OnboardTuning no_gate;
  no_gate.gate_nis = 0.0;
  const OnboardConfig onboard = make_onboard_config(sensor_noise(cfg), v.camera_model, v.C_EK_model, no_gate);
  const ReplayResult r = replay_task(v, task_config_for(v, onboard, sensor_noise(cfg)));
  EXPECT_EQ(r.estimate.accepted, 3u * 12u * 2u);
  EXPECT_LT(error_arcsec(v.truth.C_EK, r.estimate.C_EK).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(KnownMarkers, OnboardEqualsWeightedBatchAndBoundIsBelowBoth) {
  // With the shared errors as nuisance states the recursive filter is the
  // sequential form of the weighted batch solution: same answer per variant.
  const sim::ScenarioConfig cfg = scenario("table3.toml");
  const sim::Simulator simulator(cfg);
  const SensorNoise noise = sensor_noise(cfg);
  for (std::uint64_t k = 0; k < 5; ++k) {
    const sim::VariantData v = simulator.run_variant(cfg.seed, k);
    const CalibrationData d = assemble(v);
    const BatchEstimate b = lsq_iterated(d, noise);
    const OnboardConfig onboard = make_onboard_config(noise, v.camera_model, v.C_EK_model);
    const ReplayResult r = replay_task(v, task_config_for(v, onboard, noise));
    const Vec3 diff = rotation_difference(b.C_EK, r.estimate.C_EK) * kArcsecPerRad;
    const Vec3 sigma = b.covariance.diagonal().cwiseSqrt() * kArcsecPerRad;
    for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(diff(i)), 0.05 * sigma(i)) << "variant " << k << " axis " << i;
    // Both claim the same covariance, and it is not below the bound.
    const Vec3 sigma_onboard = r.estimate.P.diagonal().cwiseSqrt() * kArcsecPerRad;
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(sigma_onboard(i), sigma(i), 0.05 * sigma(i));
    const Mat3 bound = known_marker_bound(assemble_truth(v), v.truth.C_EK, noise);
    for (int i = 0; i < 3; ++i) EXPECT_GT(b.covariance(i, i), 0.8 * bound(i, i));
  }
}

TEST(KnownMarkers, GeoreferencingWithTheTrueAlignmentIsExactWithoutNoise) {
  const sim::ScenarioConfig cfg = noise_free_with_theta(10.0 * kRadPerArcmin);
  const sim::Simulator simulator(cfg);
  const sim::VariantData ref = simulator.run_referencing_pass(3, 1);
  const CalibrationData d = assemble(ref);
  for (const auto& m : ref.truth.markers) {
    if (m.area_index != 2) continue;
    const auto g = georeference(d, m.marker_id, ref.truth.C_EK);
    ASSERT_TRUE(g.has_value()) << m.marker_id;
    EXPECT_EQ(g->lines, 12);
    EXPECT_LT((g->r_J - m.r_J).norm(), 1e-3) << m.marker_id;
    // With the model C*_EK instead, a 10-arcmin misalignment misplaces it by kilometres.
    EXPECT_GT((georeference(d, m.marker_id, ref.C_EK_model)->r_J - m.r_J).norm(), 100.0);
  }
}

TEST(MonteCarlo, ResultsDoNotDependOnTheThreadCount) {
  const auto fn = [](std::uint64_t k) {
    sim::Rng rng = sim::Rng::for_variant(42, k);
    const double a = rng.normal(), b = rng.normal(), c = rng.normal();
    return Vec3(a, b, c);
  };
  const auto one = run_monte_carlo(40, 1, fn, ProgressOptions{false, ""});
  const auto four = run_monte_carlo(40, 4, fn, ProgressOptions{false, ""});
  ASSERT_EQ(one.size(), four.size());
  for (std::size_t k = 0; k < one.size(); ++k) EXPECT_EQ(one[k], four[k]);
  const Statistics s = statistics(one);
  EXPECT_EQ(s.n, 40);
  EXPECT_LT(s.mean.cwiseAbs().maxCoeff(), 4.0 / std::sqrt(40.0));
}

TEST(MonteCarlo, AFailingVariantIsReportedWithItsNumber) {
  const auto fn = [](std::uint64_t k) -> Vec3 {
    if (k == 3) throw std::runtime_error("boom");
    return Vec3::Zero();
  };
  try {
    run_monte_carlo(8, 2, fn, ProgressOptions{false, ""});
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("variant 3: boom"), std::string::npos) << e.what();
  }
}

TEST(Experiment, SmallKnownMarkerRunIsDeterministicAndSane) {
  ExperimentOptions opt;
  opt.runs = 6;
  opt.seed = 11;
  opt.threads = 2;
  opt.n_st = {1};
  opt.progress = false;
  opt.referencing = true;
  const auto a = run_known_marker_experiment(scenario("table3.toml"), opt);
  opt.threads = 1;
  const auto b = run_known_marker_experiment(scenario("table3.toml"), opt);
  ASSERT_EQ(a.calibration.size(), 5u);  // four methods and the bound
  ASSERT_EQ(a.referencing.size(), 4u);
  for (std::size_t i = 0; i < a.calibration.size(); ++i) {
    EXPECT_EQ(a.calibration[i].method, b.calibration[i].method);
    EXPECT_EQ(a.calibration[i].mean, b.calibration[i].mean);
    EXPECT_EQ(a.calibration[i].std, b.calibration[i].std);
    EXPECT_EQ(a.calibration[i].n, 6);
  }
  for (std::size_t i = 0; i < a.referencing.size(); ++i) {
    EXPECT_EQ(a.referencing[i].method, b.referencing[i].method);
    EXPECT_EQ(a.referencing[i].mean, b.referencing[i].mean);
    EXPECT_EQ(a.referencing[i].std, b.referencing[i].std);
    EXPECT_EQ(a.referencing[i].n, 6);
  }
  // Sizes, against the bound row (sigma_b = rms of the per-variant bound, about
  // 0.8 / 0.8 / 14.5 arcsec). n = 6 variants: a sample std has a standard
  // deviation of sigma / sqrt(2 (n - 1)) = 0.32 sigma and a mean sigma / sqrt(n),
  // so at 3.5 of those the efficient estimators (weighted batch, onboard) lie
  // below 2.1 sigma_b with a mean within 1.4 sigma_b. The paper's two methods
  // are not efficient (the observer's theta3 is ~2.3 sigma_b at 100 variants,
  // docs/results.md): for them only "not below the bound's order" and "below
  // 3 x 2.1 sigma_b". The statistically sharper check, at 30 variants and with
  // the geo-referencing, is NaturalSize.EfficientEstimatorsAndReferencingAreAtTheBound.
  const TableRow& bound = a.calibration.back();
  ASSERT_EQ(bound.method, "bound");
  const double n = 6.0;
  const double upper = 1.0 + 3.5 / std::sqrt(2.0 * (n - 1.0));
  for (std::size_t i = 0; i + 1 < a.calibration.size(); ++i) {
    const TableRow& r = a.calibration[i];
    const bool efficient = r.method == "lsq_iterated" || r.method == "onboard";
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT(r.std(k), (efficient ? 1.0 : 3.0) * upper * bound.std(k)) << r.method << " axis " << k;
      if (efficient) {
        EXPECT_LT(std::abs(r.mean(k)), 3.5 * bound.std(k) / std::sqrt(n)) << r.method << " axis " << k;
      }
    }
  }
}

TEST(KnownMarkers, OnboardCovarianceIsConsistentWithItsErrors) {
  // Normalised squared errors (error / sigma from P)^2, averaged over variants:
  // near 1 for a consistent filter. 40 variants: chi-square(40)/40 lies in
  // [0.52, 1.59] with probability 99.8 %.
  const sim::ScenarioConfig cfg = scenario("table3.toml");
  const sim::Simulator simulator(cfg);
  const SensorNoise noise = sensor_noise(cfg);
  constexpr int kRuns = 40;
  Vec3 nees = Vec3::Zero();
  Vec3 nees_paper = Vec3::Zero();
  for (int k = 0; k < kRuns; ++k) {
    const sim::VariantData v = simulator.run_variant(cfg.seed + 1000, static_cast<std::uint64_t>(k));
    const auto r = replay_task(v, task_config_for(v, make_onboard_config(noise, v.camera_model, v.C_EK_model), noise));
    const Vec3 e = rotation_difference(r.estimate.C_EK, v.truth.C_EK);
    nees += e.cwiseAbs2().cwiseQuotient(r.estimate.P.diagonal());
    // The paper's observer folds the shared errors into alpha: its P is not its error.
    const auto p = replay_task(v, task_config_for(v, make_paper_observer_config(noise, v.camera_model, v.C_EK_model,
                                                                              cfg.misalignment.sigma_theta_rad),
                                                  noise));
    const Vec3 ep = rotation_difference(p.estimate.C_EK, v.truth.C_EK);
    nees_paper += ep.cwiseAbs2().cwiseQuotient(p.estimate.P.diagonal());
  }
  nees /= kRuns;
  nees_paper /= kRuns;
  for (int i = 0; i < 3; ++i) {
    EXPECT_GT(nees(i), 0.52) << "axis " << i;
    EXPECT_LT(nees(i), 1.59) << "axis " << i;
  }
  EXPECT_LT(nees_paper(2), 0.2);  // claims a theta3 sigma several times its error
}

namespace {

// The scenario with every sensor error scaled by `factor` (the geometry, and
// with it the aim error, unchanged).
sim::ScenarioConfig scaled_sensor_errors(sim::ScenarioConfig cfg, double factor) {
  cfg.star_tracker.sigma_rad *= factor;
  cfg.gps.position_sigma_m *= factor;
  cfg.gps.velocity_sigma_m_per_s *= factor;
  cfg.catalogue.sigma_per_axis_m *= factor;
  cfg.camera.reading_error_halfwidth_m *= factor;
  cfg.camera.focal_length_rel_sigma *= factor;
  return cfg;
}

// The weighted batch with the onboard filter's prior on theta added (mean zero
// at C*_EK, covariance P0), to first order: what the filter should reproduce.
struct Estimate {
  Vec3 theta;
  Mat3 P;
};
Estimate batch_with_prior(const BatchEstimate& b, const Mat3& P0) {
  const Mat3 N = b.covariance.inverse();
  const Mat3 P = (N + P0.inverse()).inverse();
  return Estimate{P * N * b.theta, P};
}

}  // namespace

TEST(KnownMarkers, OnboardEqualsWeightedBatchToFirstOrderSoEveryNuisanceColumnCounts) {
  // The filter with nuisance states is the sequential form of the weighted batch
  // (with the filter's prior): the two differ by the second-order remainder of
  // the linearisation only, which shrinks with the sensor errors and theta,
  // whereas a nuisance column off by a factor - in the filter, or in the batch's
  // covariance - moves theta and P by a fixed fraction of sigma. Hence sensor
  // errors / 100 and a 10-arcsec theta (noisy, seeded data). Observed over the 8
  // variants: theta agrees to 3.9e-5 sigma and P to 4.8e-6 (correlation units)
  // with two catalogued markers, 8.1e-4 and 2.0e-4 with one; the tolerances are
  // 4x those. Planted, each of these made the test fail (worst variant, in
  // multiples of the tolerance; two markers | one marker): the filter's focal
  // column x1.1 (theta 3.2 | theta 8.3, P 18) and x2 (theta 14 | theta 98, P 209);
  // its GPS column x2 (theta 80, P 4133 | theta 6.2, P 99) and x0 (theta 30,
  // P 1379 | theta 2.1, P 33); the batch's focal sensitivity x2 (theta 14 |
  // theta 91, P 179). No other test caught any of them.
  struct Case {
    const char* name;
    std::vector<int> catalogue;
    double tol_theta_sigma;
    double tol_P;
  };
  // Two markers (Table 3): the tracker, GPS and catalogue columns shape P; the
  // focal scale is fixed by the markers' separation and enters theta only.
  // One marker: the focal scale is nearly degenerate with theta1,2, and its prior
  // sets how the filter splits the two.
  const Case cases[] = {{"two markers", {1, 16}, 1.5e-4, 2e-5}, {"one marker", {1}, 3e-3, 8e-4}};
  for (const Case& c : cases) {
    sim::ScenarioConfig cfg = scaled_sensor_errors(scenario("table3.toml"), 0.01);
    cfg.catalogue.markers = c.catalogue;
    cfg.misalignment.sigma_theta_rad = 10.0 * kRadPerArcsec;
    const sim::Simulator simulator(cfg);
    const SensorNoise noise = sensor_noise(cfg);
    for (std::uint64_t k = 0; k < 8; ++k) {
      const sim::VariantData v = simulator.run_variant(cfg.seed, k);
      const OnboardConfig onboard = make_onboard_config(noise, v.camera_model, v.C_EK_model);
      // Both with the full Earth orientation model: at sensor errors / 100 the
      // onboard default's held precession-nutation (0.038 mas, its own test)
      // would show as 7e-4 sigma, which is not what this test is about.
      TaskConfig tc = task_config_for(v, onboard, noise);
      tc.precession_nutation_hold_s = 0.0;
      const ReplayResult r = replay_task(v, tc);
      ASSERT_EQ(r.estimate.accepted, 3u * 12u * c.catalogue.size());
      const Estimate batch = batch_with_prior(lsq_iterated(assemble(v), noise), onboard.P0);
      const Vec3 sigma = batch.P.diagonal().cwiseSqrt();
      const Vec3 d_theta = (r.estimate.theta_hat - batch.theta).cwiseQuotient(sigma);
      const Mat3 d_P = (r.estimate.P - batch.P).cwiseQuotient(sigma * sigma.transpose());
      EXPECT_LT(d_theta.cwiseAbs().maxCoeff(), c.tol_theta_sigma) << c.name << ", variant " << k;
      EXPECT_LT(d_P.cwiseAbs().maxCoeff(), c.tol_P) << c.name << ", variant " << k;
    }
  }
}
