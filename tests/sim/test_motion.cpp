// A moving misalignment in the simulator (sim/motion.hpp, [misalignment.motion], [campaign]).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "calib/core/rotations.hpp"
#include "calib/sim/motion.hpp"
#include "calib/sim/simulator.hpp"
#include "scenario_text.hpp"

using namespace calib;
using namespace calib::sim;
using namespace calib::sim::test;

namespace {

MotionConfig thermal() {
  MotionConfig m;
  m.rate_rad_per_s = Vec3(2.0, -1.0, 3.0) * kRadPerArcsec / 86400.0;
  m.amplitude1_rad = Vec3(4.0, 3.0, 6.0) * kRadPerArcsec;
  m.phase1_rad = Vec3(0.0, 1.0, 2.0);
  m.amplitude2_rad = Vec3(1.5, 1.0, 2.0) * kRadPerArcsec;
  m.random_walk_rad2_per_s = Vec3::Constant(std::pow(0.5 * kRadPerArcsec, 2) / 3600.0);
  return m;
}

}  // namespace

TEST(Motion, AbsentKeysLeaveThetaConstantAtEveryExposure) {
  const Simulator sim{ScenarioConfig{}};
  const VariantData v = sim.run_variant(1, 0);
  EXPECT_FALSE(v.truth.moving);
  ASSERT_FALSE(v.truth.exposures.empty());
  for (const ExposureTruth& e : v.truth.exposures) EXPECT_EQ(e.theta, v.truth.theta);
}

TEST(Motion, NoiseFreeSensorsFollowTheMovingTruth) {
  // Every sensor exact: at each exposure the tracker's attitude and the camera's
  // close with C_EK(t) = rot_exp(theta(t)) C*_EK, and theta(t) is the logged truth.
  ScenarioConfig cfg = noise_free(ScenarioConfig{});
  cfg.misalignment.sigma_theta_rad = 10.0 * kRadPerArcmin;
  cfg.misalignment.motion = thermal();
  const Simulator sim(cfg);
  const VariantData v = sim.run_variant(5, 3);
  ASSERT_TRUE(v.truth.moving);
  double moved = 0.0;
  for (const ExposureTruth& e : v.truth.exposures) {
    EXPECT_EQ(e.theta, v.truth.motion.theta(e.t_s));
    const Mat3 C_EK = rot_exp(e.theta) * v.C_EK_model;
    EXPECT_LT(rotation_difference(e.C_JK, e.C_JE * C_EK).norm(), 1e-14);
    const auto it = std::find_if(v.star_tracker.begin(), v.star_tracker.end(), [&](const auto& s) { return s.t_s == e.t_s; });
    ASSERT_NE(it, v.star_tracker.end());
    const Mat3 C_JE = e.C_JI * dcm_from_quaternion(it->q_IE).value;
    EXPECT_LT(rotation_difference(C_JE, e.C_JE).norm(), 1e-14);
    moved = std::max(moved, (e.theta - v.truth.theta).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(moved, 1.0 * kRadPerArcsec);  // it does move, by arcseconds
  // theta(0) is the constant draw; the deterministic part is the time model's.
  EXPECT_LT((v.truth.motion.deterministic(0.0) - v.truth.theta - thermal().amplitude1_rad.cwiseProduct(
                 thermal().phase1_rad.array().cos().matrix()) - thermal().amplitude2_rad).cwiseAbs().maxCoeff(), 1e-18);
}

TEST(Motion, RandomWalkIncrementsHaveTheConfiguredVariance) {
  // 20000 knots per axis: the sample variance of the increments is within 5 %
  // of q * step (its relative sigma is sqrt(2 / 20000) = 1 %), and in between
  // the walk is the straight line.
  MotionConfig m;
  m.random_walk_rad2_per_s = Vec3(1.0, 4.0, 9.0) * 1e-12;
  m.random_walk_step_s = 10.0;
  Rng rng(3);
  const MisalignmentMotion motion(m, 5900.0, Vec3::Zero(), 200000.0, rng);
  Vec3 sum = Vec3::Zero();
  int n = 0;
  for (double t = 10.0; t <= 200000.0; t += 10.0, ++n) sum += (motion.theta(t) - motion.theta(t - 10.0)).cwiseAbs2();
  const Vec3 var = sum / n;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(var(i) / (m.random_walk_rad2_per_s(i) * 10.0), 1.0, 0.05) << i;
  EXPECT_EQ(motion.theta(0.0), Vec3::Zero());
  const Vec3 mid = motion.theta(1005.0);
  EXPECT_LT((mid - 0.5 * (motion.theta(1000.0) + motion.theta(1010.0))).norm(), 1e-20);
}

TEST(Motion, CampaignScenarioRepeatsTheAreasOnSuccessiveRevolutions) {
  const ScenarioConfig c = load_scenario(kScenarioDir + "/campaign_thermal.toml");
  ASSERT_EQ(c.campaign.revolutions, 24);
  ASSERT_EQ(c.areas.size(), 5u * 24u);
  EXPECT_EQ(c.areas[0].name, "A");
  EXPECT_EQ(c.areas[5].name, "A.1");
  EXPECT_EQ(c.areas[5].revolution, 1);
  EXPECT_EQ(c.areas[119].name, "E.23");
  EXPECT_TRUE(c.misalignment.motion.enabled());
  EXPECT_NEAR(c.misalignment.motion.amplitude1_rad(2), 6.0 * kRadPerArcsec, 1e-18);
  EXPECT_NEAR(std::sqrt(c.misalignment.motion.random_walk_rad2_per_s(0) * 3600.0), 0.2 * kRadPerArcsec, 1e-18);
  EXPECT_NEAR(motion_period_s(c), 5880.0, 20.0);  // Kepler period at 670 km
}

TEST(Motion, BadKeysAreNamedWithTheirLine) {
  const std::string text = read_text(kScenarioDir + "/campaign_thermal.toml");
  auto edit = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const auto p = t.find(from);
    EXPECT_NE(p, std::string::npos) << from;
    return t.replace(p, from.size(), to);
  };
  const std::string typo = error_of(edit("harmonic1_phase_deg", "harmonic1_phase_degs"));
  EXPECT_TRUE(contains(typo, "bad.toml:")) << typo;
  EXPECT_TRUE(contains(typo, "misalignment.motion.harmonic1_phase_degs: unknown key")) << typo;
  const std::string neg = error_of(edit("harmonic1_amplitude_arcsec = [4.0", "harmonic1_amplitude_arcsec = [-4.0"));
  EXPECT_TRUE(contains(neg, "misalignment.motion.harmonic1_amplitude_arcsec")) << neg;
  const std::string revs = error_of(edit("revolutions = 24", "revolutions = 0"));
  EXPECT_TRUE(contains(revs, "campaign.revolutions: expected 1..200")) << revs;
  const std::string walk = error_of(edit("random_walk_arcsec_per_sqrt_hour = [0.2", "random_walk_arcsec_per_sqrt_hour = [-0.2"));
  EXPECT_TRUE(contains(walk, "random_walk_arcsec_per_sqrt_hour: expected values >= 0")) << walk;
}
