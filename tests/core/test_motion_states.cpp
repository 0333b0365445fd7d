// The onboard motion states (docs/tracking.md section 2): theta(t) = theta0 +
// J(t) m with the shared time model's columns after the constant. Their rows
// of (11) and the published theta(t) covariance against finite differences,
// the published estimate against its definition, and a noise-free harmonic
// truth tracked where the constant filter cannot follow it.
#include <gtest/gtest.h>

#include <cmath>
#include <utility>

#include "calib/core/measurement.hpp"
#include "calib/core/onboard_calibrator.hpp"
#include "calib/core/rotations.hpp"
#include "calib/core/scoring.hpp"
#include "calib/core/time_model.hpp"
#include "fd.hpp"
#include "synthetic.hpp"

using namespace calib;
using calib::synth::make_scene;

namespace {

constexpr double kPeriod = 5880.0;

MotionModel two_harmonics_and_rate() {
  MotionModel m;
  m.period_s = kPeriod;
  m.t_ref_s = 100.0;
  m.harmonics = 2;
  m.harmonic_sigma_rad = 10.0 * kRadPerArcsec;
  m.rate_sigma_rad_per_s = 10.0 * kRadPerArcsec / 86400.0;
  return m;
}

// A motion state vector of arcsec size (rate in arcsec/day).
MotionStates some_motion() {
  MotionStates m;
  m.head<3>() = Vec3(2.0, -1.0, 3.0) * kRadPerArcsec / 86400.0;
  for (int k = 3; k < kMotionStates; ++k) m(k) = (0.7 * k - 6.0) * kRadPerArcsec;
  return m;
}

// d f / d m by central differences, f: motion states -> R^3, one step per column's scale.
template <class F>
MotionJacobian numeric_motion_jacobian(F f, const MotionStates& m0, const MotionStates& step) {
  MotionJacobian J;
  for (int k = 0; k < kMotionStates; ++k) {
    MotionStates dm = MotionStates::Zero();
    dm(k) = step(k);
    J.col(k) = (f(m0 + dm) - f(m0 - dm)) / (2.0 * step(k));
  }
  return J;
}

// Steps that move theta(t) by ~1e-7 rad: the rate's is over t - t_ref.
MotionStates fd_steps(const MotionModel& model, double t) {
  MotionStates h = MotionStates::Constant(1e-7);                   // rad
  h.head<3>().setConstant(1e-7 / std::abs(t - model.t_ref_s));    // rad/s
  return h;
}

}  // namespace

TEST(MotionStates, MeasurementRowsMatchFiniteDifferences) {
  // The residual z of (11) at C_EK(t) = rot_exp(J(t) m) C_EK0 moves by -H J dm
  // for a change dm of the motion states: the rows the calibrator gives them
  // are motion_rows(B^T H, J) (y = z + H (theta0 + J m)).
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * 10.0 * kRadPerArcmin);
  const MotionModel model = two_harmonics_and_rate();
  const Mat3 C0 = rot_exp(Vec3(0.3, 0.2, -0.4) * kRadPerArcmin);
  for (const double t : {160.0, 2500.0, 86400.0 + 1234.0}) {
    const MotionJacobian J = motion_jacobian(model, t);
    // At m = 0 the rows are exact; at an arcsec-size motion they hold to first
    // order in |J m| (~5e-5 rad): rot_exp(J (m + dm)) = rot_exp(J_l J dm) rot_exp(J m)
    // with J_l = E3 + O(|J m|), the same first-order step as theta's own rows.
    for (const auto& [m0, tolerance] : {std::pair{MotionStates::Zero().eval(), 1e-6}, std::pair{some_motion(), 3e-4}})
    for (int i : {0, 7}) {
      const MarkerObservation o = synth::observation(s, i, 1);
      const Vec3 e_K = line_of_sight(s.camera, o.x_m, o.y_m).value;
      auto z = [&](const MotionStates& m) {
        return known_marker_rows(o.C_JE, motion_C_EK(C0, J, m), e_K, o.R_J, o.r_J).value.z;
      };
      const KnownMarkerRows rows = known_marker_rows(o.C_JE, motion_C_EK(C0, J, m0), e_K, o.R_J, o.r_J).value;
      const MotionJacobian numeric = numeric_motion_jacobian(z, m0, fd_steps(model, t));
      const MotionJacobian analytic = -motion_rows<3>(rows.H, J);
      // Per term, 3 x 3 (the rate's is ~1e5 times the others'), relative to its largest entry.
      const Eigen::Matrix<double, 3, 2> B = tangent_basis(rows.e_model_J.normalized());
      const Eigen::Matrix<double, 2, 3> BtH = B.transpose() * rows.H;
      const Eigen::Matrix<double, 2, kMotionStates> tangent_numeric = B.transpose() * numeric;
      const Eigen::Matrix<double, 2, kMotionStates> tangent = -motion_rows<2>(BtH, J);
      for (int k = 0; k < kMotionTerms; ++k) {
        EXPECT_LT(synth::relative_error(numeric.middleCols<3>(3 * k), analytic.middleCols<3>(3 * k)), tolerance)
            << "t " << t << " image " << i << " term " << k + 1 << " |m| " << m0.norm();
        // The tangent rows the filter processes: B^T of the same.
        EXPECT_LT(synth::relative_error(tangent_numeric.middleCols<3>(3 * k), tangent.middleCols<3>(3 * k)), tolerance)
            << "tangent rows, t " << t << " term " << k + 1;
      }
    }
  }
}

TEST(MotionStates, PublishedThetaSelectorMatchesFiniteDifferences) {
  // The published C_EK(t) = rot_exp(J m) rot_exp(theta) C_EK0 as a function of
  // the observer's theta and motion states: its error rotation
  // rot_log(C(x) C(x0)^T) moves by A dx, A = theta_at_selector(J), to first
  // order in the motion itself (|J m| ~ 1e-4 rad here), so P of theta(t) is A P A^T.
  const MotionModel model = two_harmonics_and_rate();
  const Mat3 C0 = rot_exp(Vec3(0.3, 0.2, -0.4) * kRadPerArcmin);
  const MotionStates m0 = some_motion();
  const Vec3 theta0 = Vec3(1.0, -2.0, 0.5) * kRadPerArcsec;
  for (const double t : {160.0, 3333.0, 90000.0}) {
    const MotionJacobian J = motion_jacobian(model, t);
    const OnboardSelector A = theta_at_selector(J);
    auto published = [&](const Vec3& th, const MotionStates& m) { return motion_C_EK(rot_exp(th) * C0, J, m); };
    const Mat3 C_ref = published(theta0, m0);
    const auto theta_fd = synth::numeric_jacobian<3>(
        [&](const Vec3& th) { return rot_log(published(th, m0) * C_ref.transpose()); }, theta0, 1e-7);
    const MotionJacobian motion_fd = numeric_motion_jacobian(
        [&](const MotionStates& m) { return rot_log(published(theta0, m) * C_ref.transpose()); }, m0, fd_steps(model, t));
    EXPECT_LT(synth::relative_error(theta_fd, Mat3(A.middleCols<3>(kThetaIndex))), 3e-4) << "t " << t;
    for (int k = 0; k < kMotionStates; ++k) {
      EXPECT_LT(synth::relative_error(motion_fd.col(k), A.col(kMotionIndex + k)), 3e-4) << "t " << t << " col " << k;
    }
    // Nothing else enters the published theta.
    EXPECT_EQ(A.leftCols<kThetaIndex>().cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ(A.middleCols<kMotionIndex - kFocalIndex>(kFocalIndex).cwiseAbs().maxCoeff(), 0.0);
  }
}

namespace {

// The base scene's pointing with a moving truth: pass p images the markers at
// t = t_p + 7 s i with C_EK(t) = rot_exp(theta(t)), theta(t) from the shared time model.
struct MovingPasses {
  synth::SyntheticScene scene;
  TimeModel model{kPeriod, 0.0};
  TimeModelCoefficients c{TimeModelCoefficients::Zero()};
  [[nodiscard]] Vec3 theta(double t) const { return time_model_theta(model, c, t); }
  [[nodiscard]] MarkerObservation observe(int pass, int i, int m) const {
    const double t = pass * 0.37 * kPeriod + 7.0 * i;
    const Mat3 C_EK = rot_exp(theta(t));
    const Mat3 C_JK = scene.images[i].C_JE * scene.C_EK_true;  // the scene's camera pointing
    const Mat3 C_JE = C_JK * C_EK.transpose();
    const Vec3 e_J = (scene.images[i].R_J - scene.markers[m]).normalized();
    const Vec3 e_K = C_EK.transpose() * C_JE.transpose() * e_J;
    const double f = scene.camera.focal_length_m;
    MarkerObservation o{C_JE, scene.images[i].R_J, scene.markers[m], f * e_K.x() / e_K.z(), f * e_K.y() / e_K.z()};
    o.image_id = static_cast<std::uint32_t>(100 * pass + i);
    o.marker_id = static_cast<std::uint32_t>(m);
    o.t_s = t;
    return o;
  }
};

MovingPasses moving_passes() {
  MovingPasses mp{make_scene(Vec3::Zero()), {}, {}};
  mp.c.segment<3>(0) = Vec3(1.0, -0.7, 1.5) * kRadPerArcmin;            // constant
  mp.c.segment<3>(6) = Vec3(4.0, 3.0, 6.0) * kRadPerArcsec;               // cos 1
  mp.c.segment<3>(9) = Vec3(-2.0, 1.0, 1.0) * kRadPerArcsec;              // sin 1
  mp.c.segment<3>(12) = Vec3(1.5, 1.0, 2.0) * kRadPerArcsec;              // cos 2
  mp.c.segment<3>(15) = Vec3(0.5, -1.0, 0.3) * kRadPerArcsec;             // sin 2
  return mp;
}

OnboardConfig moving_config(const MovingPasses& mp, const MotionModel& motion) {
  OnboardConfig c;
  c.camera = mp.scene.camera;
  c.P0 = Mat3::Identity() * kRadPerDeg * kRadPerDeg;
  const double row = 0.01 * kRadPerArcsec;
  c.observer = FuzzyObserverParams{row * row, row * row, Vec3::Zero()};
  c.motion = motion;
  return c;
}

}  // namespace

TEST(MotionStates, NoiseFreeHarmonicTruthIsTrackedWhereTheConstantFilterLags) {
  const MovingPasses mp = moving_passes();
  MotionModel motion;
  motion.period_s = kPeriod;
  motion.harmonics = 2;
  motion.harmonic_sigma_rad = 20.0 * kRadPerArcsec;
  OnboardCalibrator harmonic, constant;
  ASSERT_EQ(harmonic.init(moving_config(mp, motion)), Status::kOk);
  ASSERT_EQ(constant.init(moving_config(mp, MotionModel{})), Status::kOk);
  EXPECT_EQ(harmonic.observer().used(), kOnboardStates);  // the motion block is in use from the start
  EXPECT_EQ(constant.observer().used(), kThetaIndex + 3);
  double worst_late = 0.0, worst_constant = 0.0;
  for (int p = 0; p < 16; ++p) {
    for (int i = 0; i < static_cast<int>(mp.scene.images.size()); ++i) {
      for (int m = 0; m < 2; ++m) {
        const MarkerObservation o = mp.observe(p, i, m);
        ASSERT_EQ(harmonic.update(o), Status::kOk);
        ASSERT_EQ(constant.update(o), Status::kOk);
        if (p < 12) continue;
        const Mat3 C_true = rot_exp(mp.theta(o.t_s));
        worst_late = std::max(worst_late, rotation_difference(C_true, harmonic.C_EK()).norm() * kArcsecPerRad);
        worst_constant =
            std::max(worst_constant, rotation_difference(C_true, constant.C_EK()).norm() * kArcsecPerRad);
      }
    }
  }
  EXPECT_LT(worst_late, 0.05) << "harmonic filter, passes 12-15";
  EXPECT_GT(worst_constant, 1.0) << "the constant filter cannot follow a 4-6 arcsec harmonic";
  // The coefficients themselves: within 0.05 arcsec of the truth.
  const MotionStates m = harmonic.motion();
  EXPECT_LT((m.segment<12>(3) - mp.c.segment<12>(6)).cwiseAbs().maxCoeff() * kArcsecPerRad, 0.05);
  EXPECT_EQ(m.head<3>().cwiseAbs().maxCoeff(), 0.0);  // the rate is off: zero variance, never moved
}

TEST(MotionStates, PublishedEstimateIsThetaAtTheLastExposure) {
  const MovingPasses mp = moving_passes();
  OnboardCalibrator cal;
  ASSERT_EQ(cal.init(moving_config(mp, two_harmonics_and_rate())), Status::kOk);
  for (int p = 0; p < 3; ++p)
    for (int i = 0; i < 12; ++i) ASSERT_EQ(cal.update(mp.observe(p, i, i % 2)), Status::kOk);
  const double t_last = mp.observe(2, 11, 1).t_s;
  const MotionJacobian J = motion_jacobian(cal.config().motion, t_last);
  EXPECT_LT(rotation_difference(cal.C_EK(), motion_C_EK(cal.C_EK0(), J, cal.motion())).norm(), 1e-14);
  EXPECT_GT(rotation_difference(cal.C_EK(), cal.C_EK0()).norm(), 1.0 * kRadPerArcsec);  // the motion is published
  const OnboardSelector A = theta_at_selector(J);
  const Mat3 dense = A * cal.observer().covariance() * A.transpose();
  EXPECT_LT((cal.covariance() - dense).cwiseAbs().maxCoeff(), 1e-10 * dense.norm());
  // Not theta0's block: after three passes theta0 and the harmonics are each
  // uncertain but anticorrelated, while theta at the last exposure is well
  // determined (its variance is the smaller one here).
  const Mat3 theta0 = cal.observer().theta_covariance();
  EXPECT_GT((cal.covariance() - theta0).norm(), 0.1 * theta0.norm());
}

TEST(MotionStates, BadMotionTuningIsRefused) {
  const MovingPasses mp = moving_passes();
  auto init = [&](auto edit) {
    MotionModel m = two_harmonics_and_rate();
    edit(m);
    return OnboardCalibrator().init(moving_config(mp, m));
  };
  EXPECT_EQ(init([](MotionModel&) {}), Status::kOk);
  EXPECT_EQ(init([](MotionModel& m) { m.harmonics = 3; }), Status::kBadParameter);
  EXPECT_EQ(init([](MotionModel& m) { m.harmonics = -1; }), Status::kBadParameter);
  EXPECT_EQ(init([](MotionModel& m) { m.harmonic_sigma_rad = -1e-6; }), Status::kBadParameter);
  EXPECT_EQ(init([](MotionModel& m) { m.rate_sigma_rad_per_s = -1e-12; }), Status::kBadParameter);
  EXPECT_EQ(init([](MotionModel& m) { m.period_s = 0.0; }), Status::kBadParameter);
  EXPECT_EQ(init([](MotionModel& m) { m.period_s = NAN; }), Status::kNonFinite);
  EXPECT_EQ(init([](MotionModel& m) { m.harmonic_sigma_rad = NAN; }), Status::kNonFinite);
  // All sigmas zero: no motion states, the period does not matter.
  EXPECT_EQ(init([](MotionModel& m) { m = MotionModel{}; }), Status::kOk);
  // A NaN exposure time cannot be placed on the time model.
  OnboardCalibrator cal;
  ASSERT_EQ(cal.init(moving_config(mp, two_harmonics_and_rate())), Status::kOk);
  MarkerObservation o = mp.observe(0, 0, 0);
  o.t_s = NAN;
  EXPECT_EQ(cal.update(o), Status::kNonFinite);
  EXPECT_EQ(cal.counters().accepted, 0u);
}

TEST(MotionStates, TakeTheLastFiveMarkerSlots) {
  // The capacity stays 58: with motion states on, 11 catalogue slots remain,
  // so a twelfth marker in view recycles one; without them the 16 do.
  const MovingPasses mp = moving_passes();
  for (const bool motion : {false, true}) {
    OnboardConfig c = moving_config(mp, motion ? two_harmonics_and_rate() : MotionModel{});
    c.nuisance.catalogue_sigma_m = 0.5;
    OnboardCalibrator cal;
    ASSERT_EQ(cal.init(c), Status::kOk);
    for (int k = 0; k < 12; ++k) {
      MarkerObservation o = mp.observe(0, k, k % 2);
      o.marker_id = static_cast<std::uint32_t>(1000 + k);
      ASSERT_EQ(cal.update(o), Status::kOk) << k;
    }
    EXPECT_EQ(cal.counters().marker_slots_recycled, motion ? 1u : 0u) << "motion " << motion;
    EXPECT_EQ(cal.observer().used(), motion ? kOnboardStates : kMarkerIndex + 3 * 12);
  }
  static_assert(kOnboardStates == 58 && kMotionIndex == 43 && kMarkerSlotsWithMotion == 11);
}
