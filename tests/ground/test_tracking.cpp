// The ground smoother / time-model fit of a moving misalignment (ground/tracking_smoother.hpp).
#include <gtest/gtest.h>

#include <cmath>

#include "calib/core/rotations.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/known_marker_lsq.hpp"
#include "calib/ground/tracking_smoother.hpp"
#include "calib/sim/motion.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

using namespace calib;
using namespace calib::ground;

TEST(TrackingSmoother, ThetaSelectorMatchesFiniteDifferences) {
  // theta(t) = S(t) x over the smoother's state: d theta / d x by central differences.
  const TimeModel m{5900.0, 0.0};
  SmootherVec x;
  for (int k = 0; k < kSmootherStates; ++k) x(k) = 1e-5 * std::sin(1.0 + k);
  const auto theta = [&](const SmootherVec& s, double t) {
    return Vec3(time_model_theta(m, s.head<kTimeModelCoefficients>(), t) + s.segment<3>(kTimeModelCoefficients));
  };
  for (const double t : {0.0, 3000.0, 90000.0}) {
    const Eigen::Matrix<double, 3, kSmootherStates> S = theta_selector(m, t);
    for (int k = 0; k < kSmootherStates; ++k) {
      SmootherVec p = x, q = x;
      p(k) += 1e-8;
      q(k) -= 1e-8;
      const Vec3 num = (theta(p, t) - theta(q, t)) / 2e-8;
      EXPECT_LT((S.col(k) - num).cwiseAbs().maxCoeff(), 1e-6 * std::max(1.0, S.col(k).cwiseAbs().maxCoeff()))
          << "t " << t << " state " << k;
    }
  }
}

TEST(TrackingSmoother, NoiseFreeFitRecoversTheThermalSignature) {
  // Two revolutions of five passes, every sensor exact, no random walk: the
  // batch fit (q = 0) returns the truth's 18 coefficients.
  sim::ScenarioConfig cfg = sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/campaign_smoke.toml");
  cfg = sim::noise_free(cfg);
  cfg.misalignment.sigma_theta_rad = 10.0 * kRadPerArcmin;
  cfg.misalignment.motion.random_walk_rad2_per_s.setZero();
  const sim::Simulator simulator(cfg);
  const sim::VariantData v = simulator.run_variant(cfg.seed, 0);
  ASSERT_TRUE(v.truth.moving);
  TrackingModel model;
  model.time = TimeModel{sim::motion_period_s(cfg), 0.0};
  model.noise = sensor_noise(cfg);
  model.noise.star_tracker_sigma_rad = Vec3::Constant(0.01 * kRadPerArcsec);  // a little weight, not zero
  const TrackingFit fit = smooth_campaign(assemble(v), model);
  const TimeModelCoefficients truth = v.truth.motion.coefficients();
  for (int k = 0; k < kTimeModelCoefficients; ++k) {
    const double scale = (k / 3 == 1) ? 86400.0 : 1.0;  // the rate per day
    EXPECT_NEAR(fit.coefficients(k) * scale / kRadPerArcsec, truth(k) * scale / kRadPerArcsec, 0.01) << "coefficient " << k;
  }
  for (const TrackedTheta& s : fit.smoothed) {
    EXPECT_LT((s.theta - v.truth.motion.theta(s.t_s)).cwiseAbs().maxCoeff(), 0.01 * kRadPerArcsec);
  }
}

TEST(TrackingSmoother, WithoutMotionItIsTheWeightedBatch) {
  // The motion's priors at ~zero and no walk: theta is a constant and the
  // smoother's estimate and covariance are those of the weighted batch
  // (lsq_iterated, every shared error marginalised).
  sim::ScenarioConfig cfg = sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/campaign_smoke.toml");
  cfg.misalignment.motion = sim::MotionConfig{};
  const sim::Simulator simulator(cfg);
  const sim::VariantData v = simulator.run_variant(cfg.seed, 1);
  const CalibrationData d = assemble(v);
  TrackingModel model;
  model.time = TimeModel{sim::motion_period_s(cfg), 0.0};
  model.noise = sensor_noise(cfg);
  model.motion_prior_rad = 1e-12;
  const TrackingFit fit = smooth_campaign(d, model);
  const BatchEstimate batch = lsq_iterated(d, model.noise);
  const TrackedTheta& last = fit.smoothed.back();
  const Vec3 sb = batch.covariance.diagonal().cwiseSqrt(), ss = last.covariance.diagonal().cwiseSqrt();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(ss(i) / sb(i), 1.0, 0.05) << "axis " << i << " smoother " << ss(i) / kRadPerArcsec << " batch "
                                          << sb(i) / kRadPerArcsec;
    EXPECT_NEAR(last.theta(i), batch.theta(i), 0.2 * sb(i)) << "axis " << i;
  }
  // theta constant: the smoothed estimate at every image is the one with all
  // the data (the RTS pass carries it back through every marker-slot reset).
  for (const TrackedTheta& s : fit.smoothed) {
    EXPECT_LT((s.theta - last.theta).cwiseAbs().maxCoeff(), 1e-3 * sb.minCoeff());
    EXPECT_LT((s.covariance - last.covariance).cwiseAbs().maxCoeff(), 1e-3 * last.covariance.cwiseAbs().maxCoeff());
  }
  EXPECT_GT((fit.filtered.front().covariance - last.covariance).norm(), last.covariance.norm());  // the filter's is not
}
