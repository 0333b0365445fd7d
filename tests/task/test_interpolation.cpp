// Interpolation of star-tracker attitude (slerp), tracker averaging and GPS
// (cubic Hermite), plus the geometry at an exposure and the MarkerObservation builder.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "calib/core/earth_orientation.hpp"
#include "calib/core/rotations.hpp"
#include "calib/task/interpolation.hpp"

namespace calib {
namespace {

bool bit_equal(const Quat& a, const Quat& b) {
  return std::memcmp(a.coeffs().data(), b.coeffs().data(), 4 * sizeof(double)) == 0;
}

double angle_between(const Quat& a, const Quat& b) {
  const Quat d = a.conjugate() * b;
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

Quat quat_exp(const Vec3& v) { return quaternion_from_dcm(rot_exp(v)); }

// Constant-rate rotation about a body axis: q(t) = q0 * exp(w t). Slerp between
// two samples of it lies on the same geodesic, so interpolation is exact up to
// rounding.
struct ConstantRate {
  Quat q0{quat_exp(Vec3(0.3, -1.1, 0.7))};
  Vec3 w{Vec3(0.004, -0.009, 0.0025)};  // rad/s, ~0.6 deg/s
  bool space_fixed{false};              // q(t) = exp(w t) * q0 instead
  Quat at(double t) const {
    const Quat e = quat_exp(w * t);
    Quat q = space_fixed ? Quat(e * q0) : Quat(q0 * e);
    q.normalize();
    return q;
  }
};

std::vector<StarTrackerSample> sample(const ConstantRate& m, double t0, double dt, int n,
                                      std::uint8_t id = 0) {
  std::vector<StarTrackerSample> s;
  for (int i = 0; i < n; ++i) {
    StarTrackerSample x;
    x.t_s = t0 + i * dt;
    x.q_IE = m.at(x.t_s);
    x.tracker_id = id;
    s.push_back(x);
  }
  return s;
}

TEST(FindBracket, Cases) {
  std::vector<GpsFix> f(4);
  f[0].t_s = 1.0;
  f[1].t_s = 2.0;
  f[2].t_s = 2.0;  // duplicate time: non-decreasing is allowed
  f[3].t_s = 5.0;
  const int n = static_cast<int>(f.size());
  EXPECT_EQ(find_bracket(f.data(), 0, 1.0, kNoGapLimit).reason, TaskRejectReason::kNoSampleYet);
  EXPECT_EQ(find_bracket(f.data(), n, 0.5, kNoGapLimit).reason, TaskRejectReason::kNotBracketed);
  EXPECT_EQ(find_bracket(f.data(), n, 5.5, kNoGapLimit).reason, TaskRejectReason::kNoSampleYet);
  EXPECT_EQ(find_bracket(f.data(), n, NAN, kNoGapLimit).reason, TaskRejectReason::kNonFinite);
  EXPECT_EQ(find_bracket(f.data(), -1, 1.0, kNoGapLimit).reason, TaskRejectReason::kBadArgument);
  EXPECT_EQ(find_bracket<GpsFix>(nullptr, 2, 1.0, kNoGapLimit).reason, TaskRejectReason::kBadArgument);
  EXPECT_EQ(find_bracket(f.data(), n, 1.0, 0.0).reason, TaskRejectReason::kBadArgument);

  auto b = find_bracket(f.data(), n, 1.0, kNoGapLimit);
  ASSERT_TRUE(b.ok());
  EXPECT_TRUE(b.value.exact());
  EXPECT_EQ(b.value.lo, 0);
  b = find_bracket(f.data(), n, 2.0, kNoGapLimit);  // first of the duplicates
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b.value.lo, 1);
  EXPECT_EQ(b.value.hi, 1);
  b = find_bracket(f.data(), n, 1.25, kNoGapLimit);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b.value.lo, 0);
  EXPECT_EQ(b.value.hi, 1);
  EXPECT_DOUBLE_EQ(b.value.u, 0.25);
  b = find_bracket(f.data(), n, 3.5, kNoGapLimit);  // between the last duplicate and 5
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b.value.lo, 2);
  EXPECT_EQ(b.value.hi, 3);
  EXPECT_EQ(find_bracket(f.data(), n, 3.5, 2.5).reason, TaskRejectReason::kSampleGap);
  EXPECT_TRUE(find_bracket(f.data(), n, 3.5, 3.0).ok());  // the gap equal to the limit passes

  EXPECT_EQ(count_at_or_before(f.data(), n, 0.0), 0);
  EXPECT_EQ(count_at_or_before(f.data(), n, 2.0), 3);
  EXPECT_EQ(count_at_or_before(f.data(), n, 9.0), 4);
}

TEST(InterpolateAttitude, ExactAtSampleTimesBitForBit) {
  ConstantRate m;
  const auto s = sample(m, 100.0, 0.1, 50);
  for (const auto& x : s) {
    const auto r = interpolate_attitude(s.data(), static_cast<int>(s.size()), x.t_s);
    ASSERT_TRUE(r.ok());
    EXPECT_TRUE(bit_equal(r.value, x.q_IE)) << x.t_s;
  }
  // Also for a stored quaternion slightly off unit norm (within tolerance): it
  // is returned as stored, not renormalised.
  auto s2 = s;
  s2[7].q_IE.coeffs() *= 1.0 + 5e-7;
  const auto r = interpolate_attitude(s2.data(), static_cast<int>(s2.size()), s2[7].t_s);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(bit_equal(r.value, s2[7].q_IE));
}

// Tolerance: the slerp angle comes from acos(q0.q1) near 1, whose rounding is
// ~eps / sin(half angle) ~ 1e-16 / 5e-4 ~ 2e-13 rad for these rates and
// spacings; 1e-11 rad (2e-6 arcsec) leaves a 50x margin and is still seven
// orders below star-tracker noise.
TEST(InterpolateAttitude, ConstantRateRotationIsExactBetweenSamples) {
  for (bool space_fixed : {false, true}) {
    for (double dt : {0.1, 0.5, 1.0}) {
      ConstantRate m;
      m.space_fixed = space_fixed;
      const auto s = sample(m, 10.0, dt, 40);
      double worst = 0.0;
      for (int i = 0; i < 39 * 7; ++i) {
        const double t = 10.0 + (i + 0.37) * dt / 7.0;
        const auto r = interpolate_attitude(s.data(), static_cast<int>(s.size()), t);
        ASSERT_TRUE(r.ok());
        worst = std::max(worst, angle_between(r.value, m.at(t)));
      }
      EXPECT_LT(worst, 1e-11) << "dt " << dt << " space_fixed " << space_fixed;
    }
  }
}

TEST(InterpolateAttitude, ShortArcWithSignFlippedSamples) {
  ConstantRate m;
  auto s = sample(m, 0.0, 0.5, 10);
  for (std::size_t i = 1; i < s.size(); i += 2) s[i].q_IE.coeffs() = -s[i].q_IE.coeffs();
  for (int i = 0; i < 9; ++i) {
    const double t = 0.5 * i + 0.2;
    const auto r = interpolate_attitude(s.data(), static_cast<int>(s.size()), t);
    ASSERT_TRUE(r.ok());
    EXPECT_LT(angle_between(r.value, m.at(t)), 1e-11);
  }
}

TEST(InterpolateAttitude, Failures) {
  ConstantRate m;
  auto s = sample(m, 0.0, 1.0, 4);
  const int n = 4;
  EXPECT_EQ(interpolate_attitude(s.data(), n, -0.1).reason, TaskRejectReason::kNotBracketed);
  EXPECT_EQ(interpolate_attitude(s.data(), n, 3.1).reason, TaskRejectReason::kNoSampleYet);
  EXPECT_EQ(interpolate_attitude(s.data(), n, 1.5, 0.9).reason, TaskRejectReason::kSampleGap);
  auto mixed = s;
  mixed[2].tracker_id = 1;
  EXPECT_EQ(interpolate_attitude(mixed.data(), n, 1.5).reason, TaskRejectReason::kBadArgument);
  auto bad = s;
  bad[2].q_IE.coeffs() *= 1.01;
  EXPECT_EQ(interpolate_attitude(bad.data(), n, 1.5).reason, TaskRejectReason::kNonUnitQuaternion);
  EXPECT_TRUE(interpolate_attitude(bad.data(), n, 0.5).ok());  // only the bracketing pair is read
  bad[2].q_IE.coeffs()(0) = NAN;
  EXPECT_EQ(interpolate_attitude(bad.data(), n, 2.0).reason, TaskRejectReason::kNonFinite);
}

// The normalised sign-aligned mean against the tangent-space mean
// q0 * exp(mean of the small rotation vectors d_k): the difference is O(d^3).
TEST(AverageAttitudes, MatchesTangentSpaceMeanForArcsecDifferences) {
  const Quat base = quat_exp(Vec3(-0.4, 0.9, 2.1));
  const Vec3 d[3] = {Vec3(5, -3, 12) * kRadPerArcsec, Vec3(-4, 6, -9) * kRadPerArcsec,
                     Vec3(2, 1, 20) * kRadPerArcsec};
  Quat q[3];
  Vec3 mean_d = Vec3::Zero();
  for (int k = 0; k < 3; ++k) {
    q[k] = base * quat_exp(d[k]);
    mean_d += d[k] / 3.0;
  }
  const Quat expected = base * quat_exp(mean_d);
  const auto r = average_attitudes(q, 3);
  ASSERT_TRUE(r.ok());
  const double err = angle_between(r.value, expected);
  // Expanding both means, the difference is a sum of third-order terms with
  // coefficients <= 1/8 + 1/24 + 1/12 = 1/4: |err| <= |d|max^3 / 4 ~ 2.6e-13 rad
  // for |d|max = 20.8 arcsec (plus rounding, ~1e-16).
  const double dmax = d[2].norm();
  EXPECT_LT(err, 0.25 * dmax * dmax * dmax + 1e-15);
  std::printf("average vs tangent mean, |d|max %.1f arcsec: %.3g rad\n", dmax * kArcsecPerRad, err);
  EXPECT_NEAR(r.value.norm(), 1.0, 1e-15);

  // Sign of the inputs does not matter.
  Quat flipped[3] = {q[0], q[1], q[2]};
  flipped[1].coeffs() = -flipped[1].coeffs();
  flipped[0].coeffs() = -flipped[0].coeffs();
  const auto rf = average_attitudes(flipped, 3);
  ASSERT_TRUE(rf.ok());
  EXPECT_LT(angle_between(rf.value, r.value), 1e-15);

  // With 20-arcmin differences the O(d^3) term is still far below an arcsec.
  // With 60x larger (20-arcmin) differences the error grows as d^3 (measured
  // 1.7e-9 rad, 0.35 milliarcsec; bound 5e-8 rad): still harmless, but the
  // method is meant for healthy, arcsec-level disagreement.
  Quat big[3];
  for (int k = 0; k < 3; ++k) big[k] = base * quat_exp(d[k] * 60.0);
  const auto rb = average_attitudes(big, 3);
  ASSERT_TRUE(rb.ok());
  const double err_big = angle_between(rb.value, base * quat_exp(mean_d * 60.0));
  const double dbig = 60.0 * dmax;
  EXPECT_LT(err_big, 0.25 * dbig * dbig * dbig);
  std::printf("average vs tangent mean, |d|max %.1f arcsec: %.3g rad\n", dbig * kArcsecPerRad, err_big);

  // Distance of each input from the mean: max |d_k - mean| to first order; the
  // second-order (BCH) term is ~|d|^2 / 2 ~ 5e-9 rad.
  double far = 0.0;
  for (const Vec3& dk : d) far = std::max(far, (dk - mean_d).norm());
  EXPECT_NEAR(max_angle_from(r.value, q, 3), far, 2e-8);
}

TEST(AverageAttitudes, SingleIsBitExactAndFailures) {
  const Quat q = quat_exp(Vec3(0.1, 0.2, 0.3));
  const auto r = average_attitudes(&q, 1);
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(bit_equal(r.value, q));
  EXPECT_EQ(average_attitudes(nullptr, 1).reason, TaskRejectReason::kBadArgument);
  EXPECT_EQ(average_attitudes(&q, 0).reason, TaskRejectReason::kBadArgument);
  Quat bad[2] = {q, q};
  bad[1].coeffs() *= 2.0;
  EXPECT_EQ(average_attitudes(bad, 2).reason, TaskRejectReason::kNonUnitQuaternion);
}

TEST(AttitudeAt, AveragesTrackersAndChecksDisagreement) {
  ConstantRate m;
  const auto a = sample(m, 0.0, 0.1, 30, 0);
  // Tracker 1 has a constant 10-arcsec offset (in frame E) and its own sampling
  // phase; q(t) * exp(d) is still a constant-rate rotation, so slerp is exact.
  const Quat offset = quat_exp(Vec3(10, 0, 0) * kRadPerArcsec);
  auto b = sample(m, 0.037, 0.1, 30, 1);
  for (auto& x : b) x.q_IE = x.q_IE * offset;
  const TrackerSpan spans[2] = {{a.data(), 30}, {b.data(), 30}};
  InterpolationTolerances tol;
  const double t = 1.234;
  const auto r = attitude_at(spans, 2, t, tol);
  ASSERT_TRUE(r.ok());
  const Quat expected = m.at(t) * quat_exp(Vec3(5, 0, 0) * kRadPerArcsec);
  EXPECT_LT(angle_between(r.value, expected), 1e-11);

  tol.max_tracker_disagreement_rad = 4.9 * kRadPerArcsec;  // each is 5 arcsec from the mean
  EXPECT_EQ(attitude_at(spans, 2, t, tol).reason, TaskRejectReason::kTrackerDisagreement);
  tol.max_tracker_disagreement_rad = 5.1 * kRadPerArcsec;
  EXPECT_TRUE(attitude_at(spans, 2, t, tol).ok());

  // Precedence: a permanent failure of one tracker beats "wait" of another;
  // t = 0.01 is before tracker 1's first sample (0.037) and inside tracker 0's data.
  const TrackerSpan partial[2] = {{a.data(), 3}, {b.data(), 30}};
  EXPECT_EQ(attitude_at(partial, 2, 0.01, tol).reason, TaskRejectReason::kNotBracketed);
  EXPECT_EQ(attitude_at(partial, 2, 1.0, tol).reason, TaskRejectReason::kNoSampleYet);
  EXPECT_EQ(attitude_at(spans, 0, t, tol).reason, TaskRejectReason::kBadArgument);
}

// Circular orbit, r = 7048 km, w = sqrt(mu / r^3) ~ 1.07e-3 rad/s. Hermite's
// error bound is dt^4/384 * max|R''''| = dt^4/384 * w^4 r ~ 1.6e-9 m at dt = 0.5 s,
// the same order as the rounding of 7e6-m coordinates (7e6 * 2.2e-16 = 1.6e-9 m).
// 1e-7 m asserted at 0.5 s (five orders inside the "cm" requirement); at 10 s
// spacing the analytic bound itself (2.6e-4 m) is checked.
struct Circle {
  double r{7048137.0};
  double w{std::sqrt(3.986004418e14 / (7048137.0 * 7048137.0 * 7048137.0))};
  Vec3 a{Vec3(0.6, 0.8, 0.0)};
  Vec3 b{Vec3(-0.8 * 0.5, 0.6 * 0.5, std::sqrt(0.75))};
  Vec3 pos(double t) const { return r * (std::cos(w * t) * a + std::sin(w * t) * b); }
  Vec3 vel(double t) const { return r * w * (-std::sin(w * t) * a + std::cos(w * t) * b); }
};

std::vector<GpsFix> fixes(const Circle& c, double dt, int n) {
  std::vector<GpsFix> f;
  for (int i = 0; i < n; ++i) {
    GpsFix g;
    g.t_s = 50.0 + i * dt;
    g.R_J = c.pos(g.t_s);
    g.V_J = c.vel(g.t_s);
    f.push_back(g);
  }
  return f;
}

TEST(InterpolateGps, ExactAtFixTimesBitForBit) {
  Circle c;
  const auto f = fixes(c, 1.0, 20);
  for (const auto& g : f) {
    const auto r = interpolate_gps(f.data(), 20, g.t_s);
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(std::memcmp(r.value.R_J.data(), g.R_J.data(), sizeof(Vec3)), 0);
    EXPECT_EQ(std::memcmp(r.value.V_J.data(), g.V_J.data(), sizeof(Vec3)), 0);
    EXPECT_EQ(r.value.t_s, g.t_s);
  }
}

TEST(InterpolateGps, CircularOrbitAccuracy) {
  Circle c;
  struct Case {
    double dt;
    double pos_tol_m;
    double vel_tol_mps;
  };
  const double w4r = std::pow(c.w, 4) * c.r;
  for (const Case k : {Case{0.5, 1e-7, 1e-7}, Case{1.0, 1e-7, 1e-7},
                       Case{10.0, std::pow(10.0, 4) / 384.0 * w4r * 1.01, 1e-4}}) {
    const auto f = fixes(c, k.dt, 30);
    double worst_p = 0.0;
    double worst_v = 0.0;
    for (int i = 0; i < 29 * 10; ++i) {
      const double t = 50.0 + (i + 0.5) * k.dt / 10.0;
      const auto r = interpolate_gps(f.data(), 30, t);
      ASSERT_TRUE(r.ok());
      EXPECT_EQ(r.value.t_s, t);
      worst_p = std::max(worst_p, (r.value.R_J - c.pos(t)).norm());
      worst_v = std::max(worst_v, (r.value.V_J - c.vel(t)).norm());
    }
    EXPECT_LT(worst_p, k.pos_tol_m) << "dt " << k.dt;
    EXPECT_LT(worst_v, k.vel_tol_mps) << "dt " << k.dt;
  }
}

TEST(InterpolateGps, Failures) {
  Circle c;
  auto f = fixes(c, 1.0, 5);
  EXPECT_EQ(interpolate_gps(f.data(), 5, 49.0).reason, TaskRejectReason::kNotBracketed);
  EXPECT_EQ(interpolate_gps(f.data(), 5, 54.5).reason, TaskRejectReason::kNoSampleYet);
  EXPECT_EQ(interpolate_gps(f.data(), 5, 51.5, 0.5).reason, TaskRejectReason::kSampleGap);
  f[2].V_J.x() = INFINITY;
  EXPECT_EQ(interpolate_gps(f.data(), 5, 51.5).reason, TaskRejectReason::kNonFinite);
}

TEST(MarkerObservation, BuildsCJEFromEarthOrientationAndAttitude) {
  EarthOrientationParams eop;
  const Quat q = quat_exp(Vec3(0.2, -0.5, 1.3));
  const Vec3 R(7.0e6, 1.0e5, -2.0e5);
  const Vec3 r(6.3e6, 2.0e4, 1.0e4);
  const double t = 1234.5;
  const Mat3 C_JI = itrs_from_gcrs(eop, t);
  const auto g = exposure_geometry(C_JI, q, R);
  ASSERT_TRUE(g.ok());
  const Mat3 expected = C_JI * dcm_from_quaternion(q).value;
  EXPECT_EQ(std::memcmp(g.value.C_JE.data(), expected.data(), sizeof(Mat3)), 0);
  EXPECT_EQ(g.value.R_J, R);
  MarkerCentroid c;
  c.x_m = 0.01;
  c.y_m = -0.02;
  c.image_id = 12;
  c.marker_id = 16;
  const auto o = make_marker_observation(g.value, r, c);
  ASSERT_TRUE(o.ok());
  EXPECT_EQ(std::memcmp(o.value.C_JE.data(), expected.data(), sizeof(Mat3)), 0);
  EXPECT_EQ(o.value.R_J, R);
  EXPECT_EQ(o.value.r_J, r);
  EXPECT_EQ(o.value.x_m, 0.01);
  EXPECT_EQ(o.value.y_m, -0.02);
  // The ids key the core's per-image and per-marker nuisance states.
  EXPECT_EQ(o.value.image_id, 12u);
  EXPECT_EQ(o.value.marker_id, 16u);

  Quat bad = q;
  bad.coeffs() *= 1.1;
  EXPECT_EQ(exposure_geometry(C_JI, bad, R).reason, TaskRejectReason::kNonUnitQuaternion);
  Mat3 nan_C = C_JI;
  nan_C(2, 1) = NAN;
  EXPECT_EQ(exposure_geometry(nan_C, q, R).reason, TaskRejectReason::kNonFinite);
  EXPECT_EQ(exposure_geometry(C_JI, q, Vec3(NAN, 0.0, 0.0)).reason, TaskRejectReason::kNonFinite);
  c.x_m = NAN;
  EXPECT_EQ(make_marker_observation(g.value, r, c).reason, TaskRejectReason::kNonFinite);
  c.x_m = 0.01;
  EXPECT_EQ(make_marker_observation(g.value, Vec3(0.0, INFINITY, 0.0), c).reason, TaskRejectReason::kNonFinite);
}

TEST(MarkerObservation, ObservationAtCombinesSensors) {
  ConstantRate m;
  Circle c;
  const auto s = sample(m, 50.0, 0.1, 100);
  const auto f = fixes(c, 1.0, 10);
  const TrackerSpan span{s.data(), 100};
  EarthOrientationParams eop;
  InterpolationTolerances tol;
  MarkerCentroid mc;
  mc.t_exposure_s = 53.21;
  mc.x_m = 0.001;
  mc.image_id = 12;
  mc.marker_id = 16;
  const Vec3 r_J(6.3e6, 0.0, 0.0);
  // The Earth's orientation is asked for once, at the exposure time, and only
  // when both sensors are available (the task caches it per exposure).
  std::vector<double> asked;
  const auto earth = [&](double t) {
    asked.push_back(t);
    return itrs_from_gcrs(eop, t);
  };
  const auto o = observation_at(earth, &span, 1, f.data(), 10, mc, r_J, tol);
  ASSERT_TRUE(o.ok());
  ASSERT_EQ(asked.size(), 1u);
  EXPECT_EQ(asked[0], mc.t_exposure_s);
  const auto q = interpolate_attitude(s.data(), 100, mc.t_exposure_s);
  const auto g = interpolate_gps(f.data(), 10, mc.t_exposure_s);
  const Mat3 C_JE = itrs_from_gcrs(eop, mc.t_exposure_s) * dcm_from_quaternion(q.value).value;
  EXPECT_EQ(std::memcmp(o.value.C_JE.data(), C_JE.data(), sizeof(Mat3)), 0);
  EXPECT_EQ(o.value.R_J, g.value.R_J);
  EXPECT_EQ(o.value.r_J, r_J);
  EXPECT_EQ(o.value.x_m, 0.001);
  EXPECT_EQ(o.value.image_id, 12u);
  EXPECT_EQ(o.value.marker_id, 16u);
  // The geometry alone (what the ground tool keeps per image) is the same.
  const auto geo = exposure_geometry_at(earth, &span, 1, f.data(), 10, mc.t_exposure_s, tol);
  ASSERT_TRUE(geo.ok());
  EXPECT_EQ(std::memcmp(geo.value.C_JE.data(), C_JE.data(), sizeof(Mat3)), 0);
  EXPECT_EQ(geo.value.R_J, g.value.R_J);

  asked.clear();
  mc.t_exposure_s = 59.5;  // tracker has data (to 59.9), GPS ends at 59: wait
  EXPECT_EQ(observation_at(earth, &span, 1, f.data(), 10, mc, r_J, tol).reason, TaskRejectReason::kNoSampleYet);
  mc.t_exposure_s = 49.95;  // before the first tracker sample and the first fix
  EXPECT_EQ(observation_at(earth, &span, 1, f.data(), 10, mc, r_J, tol).reason, TaskRejectReason::kNotBracketed);
  mc.t_exposure_s = 55.0;  // GPS bracketed, but one tracker of two ends at 54.9: its failure, and no C_JI
  const auto early = sample(m, 50.0, 0.1, 50);
  const TrackerSpan two[2] = {span, TrackerSpan{early.data(), 50}};
  EXPECT_EQ(observation_at(earth, two, 2, f.data(), 10, mc, r_J, tol).reason, TaskRejectReason::kNoSampleYet);
  mc.t_exposure_s = NAN;
  EXPECT_EQ(observation_at(earth, &span, 1, f.data(), 10, mc, r_J, tol).reason, TaskRejectReason::kNonFinite);
  EXPECT_TRUE(asked.empty());
}

}  // namespace
}  // namespace calib
