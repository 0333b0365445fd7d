// The ground smoother / time-model fit of a moving misalignment (ground/tracking_smoother.hpp).
#include <gtest/gtest.h>

#include <cmath>

#include "calib/core/rotations.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/known_marker_lsq.hpp"
#include "calib/ground/tracking_score.hpp"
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

// The score of a track (ground/tracking_score.hpp): against a zero truth an
// estimate theta_hat is the rotation error -theta_hat whatever C*_EK is; the
// squares add per axis, the NEES is e^T P^-1 e, an estimate without a truth is
// not counted and the late statistics take the estimates after t_mid only.
TEST(TrackingScore, ErrorsAddPerAxisAndTheLateOnesApart) {
  const Mat3 C_model = rot_exp(Vec3(0.3, -0.2, 0.1));
  const Mat3 P = Vec3(1e-12, 4e-12, 9e-12).asDiagonal();
  std::vector<TrackedTheta> track;
  for (int k = 0; k < 4; ++k) {
    track.push_back(TrackedTheta{static_cast<double>(k), 0, Vec3(1e-6 * (k + 1), -2e-6, 3e-6 * k), P});
  }
  TrackingStats all, late;
  add_tracking_errors(
      track, C_model,
      [](const TrackedTheta& e) { return e.t_s == 2.0 ? std::nullopt : std::optional<Vec3>(Vec3::Zero()); }, all,
      &late, 1.5);
  Vec3 sum_sq = Vec3::Zero();
  double nees = 0.0;
  for (const int k : {0, 1, 3}) {
    sum_sq += track[k].theta.cwiseAbs2();
    nees += track[k].theta.dot(P.inverse() * track[k].theta);
  }
  EXPECT_EQ(all.n, 3);
  EXPECT_LT((all.sum_sq - sum_sq).cwiseAbs().maxCoeff(), 1e-9 * sum_sq.maxCoeff());
  EXPECT_NEAR(all.nees_sum, nees, 1e-9 * nees);
  EXPECT_NEAR(all.nees(), nees / 3.0, 1e-9 * nees);
  EXPECT_EQ(late.n, 1);  // t = 3 only: t = 2 has no truth
  EXPECT_LT((late.sum_sq - track[3].theta.cwiseAbs2()).cwiseAbs().maxCoeff(), 1e-9 * sum_sq.maxCoeff());
  EXPECT_LT((all.rms_arcsec() - (sum_sq / 3.0).cwiseSqrt() / kRadPerArcsec).cwiseAbs().maxCoeff(), 1e-9);
}
