#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <cstdio>
#include <algorithm>

#include "calib/core/earth_orientation.hpp"
#include "calib/sim/earth.hpp"
#include "calib/sim/orbit.hpp"
#include "calib/sim/simulator.hpp"
#include "calib/sim/scenario.hpp"

using namespace calib;
using namespace calib::sim;

namespace {

const EarthOrientationParams kEop{};

Orbit default_orbit(double step_s = OrbitConfig{}.step_s, double span_s = 3.0 * 5900.0) {
  OrbitConfig cfg;
  cfg.step_s = step_s;
  return Orbit(cfg, j2_pole(kEop, cfg.pole), span_s);
}

// U = mu/r [1 - J2 (Re/r)^2 (3 sin^2(phi) - 1)/2], whose gradient the acceleration must be.
double potential(const Vec3& R, const Vec3& pole) {
  const double r = R.norm(), s = R.dot(pole) / r;
  return kEarthMu / r * (1.0 - kEarthJ2 * std::pow(kEarthRadius / r, 2) * 0.5 * (3 * s * s - 1));
}

}  // namespace

TEST(Orbit, AccelerationIsTheGradientOfTheJ2Potential) {
  const Vec3 pole = Vec3(0.1, -0.2, 1.0).normalized();
  const Vec3 R(3.1e6, -4.2e6, 4.9e6);
  const Vec3 a = gravity_acceleration(R, pole);
  const double h = 1.0;
  for (int i = 0; i < 3; ++i) {
    const Vec3 d = Vec3::Unit(i) * h;
    const double g = (potential(R + d, pole) - potential(R - d, pole)) / (2 * h);
    EXPECT_NEAR(a(i), g, 1e-9 * a.norm());
  }
}

TEST(Orbit, AltitudeNear670Km) {
  const Orbit orbit = default_orbit();
  for (double t = 0.0; t <= orbit.t_end(); t += 30.0) {
    const EarthFixedState s = earth_fixed_state(kEop, orbit, t);
    const double h = geodetic_from_ecef(s.R_J).h_m;
    // Over the ellipsoid: 670 km at the equator, up to ~21 km more over the
    // poles (flattening), and a few km of J2 short-period radius variation.
    EXPECT_GT(h, 660e3) << t;
    EXPECT_LT(h, 700e3) << t;
  }
}

TEST(Orbit, DefaultStepIsWithin1mmOfAFineIntegration) {
  // Interpolated states at arbitrary times (not nodes) against a 0.5 s
  // integration whose own RK4 error is ~4^4 times smaller.
  const Orbit coarse = default_orbit(), fine = default_orbit(0.5);
  double worst_R = 0.0, worst_V = 0.0;
  for (double t = 0.0; t <= coarse.t_end(); t += 37.37) {
    const OrbitState a = coarse.state(t), b = fine.state(t);
    worst_R = std::max(worst_R, (a.R_I - b.R_I).norm());
    worst_V = std::max(worst_V, (a.V_I - b.V_I).norm());
  }
  EXPECT_LT(worst_R, 1e-4);  // measured 6e-5 m over 3 revolutions at 2 s
  EXPECT_LT(worst_V, 1e-5);
  RecordProperty("worst_position_error_m", std::to_string(worst_R));
}

TEST(Orbit, StateAtNodesIsExactAndOutOfRangeThrows) {
  const Orbit orbit = default_orbit(OrbitConfig{}.step_s, 100.0);
  EXPECT_NO_THROW((void)orbit.state(orbit.t_end()));
  EXPECT_THROW((void)orbit.state(-1e-3), std::out_of_range);
  EXPECT_THROW((void)orbit.state(orbit.t_end() + 1.0), std::out_of_range);
  const OrbitState s0 = orbit.state(0.0);
  const OrbitState i0 = initial_state(OrbitConfig{}, orbit.pole());
  EXPECT_EQ(s0.R_I, i0.R_I);
  EXPECT_EQ(s0.V_I, i0.V_I);
}

TEST(Orbit, J2NodalRegressionIsSunSynchronous) {
  // Node longitude at two successive ascending nodes (where the osculating
  // elements' short-period terms repeat, so their difference is secular).
  const Orbit orbit = default_orbit(OrbitConfig{}.step_s, 2.2 * 5900.0);
  const Vec3 p = orbit.pole();
  const Vec3 x = (Vec3::UnitX() - Vec3::UnitX().dot(p) * p).normalized();
  const Vec3 y = p.cross(x);
  const auto z = [&](double t) { return orbit.state(t).R_I.dot(p); };
  std::vector<double> nodes;
  for (double t = 10.0; t < orbit.t_end() && nodes.size() < 2; t += 10.0) {
    if (z(t - 10.0) < 0.0 && z(t) >= 0.0) {
      double lo = t - 10.0, hi = t;
      for (int i = 0; i < 60; ++i) ((z(0.5 * (lo + hi)) < 0.0) ? lo : hi) = 0.5 * (lo + hi);
      nodes.push_back(0.5 * (lo + hi));
    }
  }
  ASSERT_EQ(nodes.size(), 2u);
  const auto raan = [&](double t) {
    const OrbitState s = orbit.state(t);
    const Vec3 h = s.R_I.cross(s.V_I);
    return std::atan2(h.dot(x), -h.dot(y));
  };
  const double rate_deg_per_day =
      (raan(nodes[1]) - raan(nodes[0])) / (nodes[1] - nodes[0]) * 86400.0 / kRadPerDeg;
  // Secular J2 theory for a = Re + 670 km, e ~ 0, i = 98 deg gives +0.978 deg/day
  // (98 deg is the rounded sun-synchronous inclination; exact would be 98.1).
  // The osculating a at the node differs from the mean a by J2 short-period
  // terms, ~1e-3 relative, i.e. 0.2 % on the rate: 1 % covers both.
  const double a = kEarthRadius + 670e3;
  const double n = std::sqrt(kEarthMu / (a * a * a));
  const double theory = -1.5 * n * kEarthJ2 * std::pow(kEarthRadius / a, 2) * std::cos(98.0 * kRadPerDeg) *
                        86400.0 / kRadPerDeg;
  EXPECT_NEAR(rate_deg_per_day, theory, 0.01 * theory);
  EXPECT_NEAR(rate_deg_per_day, 0.9856, 0.02 * 0.9856);  // the Sun's mean motion
  RecordProperty("nodal_rate_deg_per_day", std::to_string(rate_deg_per_day));
}

TEST(EarthFixed, VelocityMatchesTheDerivativeOfPosition) {
  const Orbit orbit = default_orbit(OrbitConfig{}.step_s, 1000.0);
  for (double t : {100.0, 432.1, 900.0}) {
    const double dt = 0.5;
    const Vec3 R1 = earth_fixed_state(kEop, orbit, t - dt).R_J;
    const Vec3 R2 = earth_fixed_state(kEop, orbit, t + dt).R_J;
    const Vec3 fd = (R2 - R1) / (2 * dt);
    // Central difference error ~ dt^2/6 |d3R/dt3| ~ 1e-3 m/s; the omega
    // approximation is far smaller.
    EXPECT_LT((earth_fixed_state(kEop, orbit, t).V_J - fd).norm(), 2e-3);
  }
}

// predict_earth_fixed_position (calib/core/earth_orientation.hpp), the task's
// GPS plausibility model, against the simulator's noise-free GPS states
// (J2 orbit, IAU 2006/2000A Earth rotation): within 5 cm after 1 s and 1 m
// after 5 s; a straight line (no gravity, no rotating frame) is metres off.
TEST(EarthFixedPrediction, FollowsTheSimulatedOrbit) {
  const calib::sim::ScenarioConfig cfg =
      calib::sim::noise_free(calib::sim::load_scenario(std::string(CALIB_SIM_SCENARIO_DIR) + "/table3.toml"));
  const calib::sim::Simulator simulator(cfg);
  const calib::sim::VariantData v = simulator.run_variant(0);
  const auto& gps = v.gps;
  ASSERT_GT(gps.size(), 20u);
  // Offsets of 1 s and 5 s at the scenario's GPS rate.
  const double period = gps[1].t_s - gps[0].t_s;
  ASSERT_GT(period, 0.0);
  const auto k1 = static_cast<std::size_t>(std::lround(1.0 / period));
  const auto k5 = static_cast<std::size_t>(std::lround(5.0 / period));
  ASSERT_GE(k1, 1u);
  double worst1 = 0.0, worst5 = 0.0, line1 = 1e300;
  int pairs = 0;
  for (std::size_t i = 0; i + k5 < gps.size(); ++i) {
    const double dt1 = gps[i + k1].t_s - gps[i].t_s, dt5 = gps[i + k5].t_s - gps[i].t_s;
    if (std::abs(dt1 - 1.0) > 1e-6 || std::abs(dt5 - 5.0) > 1e-6) continue;  // across a gap between passes
    const auto error = [&](std::size_t j, double dt) {
      return (calib::predict_earth_fixed_position(gps[i].R_J, gps[i].V_J, dt) - gps[j].R_J).norm();
    };
    worst1 = std::max(worst1, error(i + k1, dt1));
    worst5 = std::max(worst5, error(i + k5, dt5));
    line1 = std::min(line1, (gps[i].R_J + dt1 * gps[i].V_J - gps[i + k1].R_J).norm());
    ++pairs;
  }
  ASSERT_GT(pairs, 10);
  EXPECT_LT(worst1, 0.05);
  EXPECT_LT(worst5, 1.0);
  EXPECT_GT(line1, 2.0);
  std::printf("[ info ] prediction error: %.3g m after 1 s, %.3g m after 5 s (straight line: >= %.3g m)\n", worst1,
              worst5, line1);
}
