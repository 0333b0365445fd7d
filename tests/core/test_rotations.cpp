#include <gtest/gtest.h>

#include <cmath>

#include "calib/core/rotations.hpp"
#include "fd.hpp"
#include "calib/sim/random.hpp"

using namespace calib;

namespace {
Vec3 random_vec(sim::Rng& rng, double scale) { return Vec3(rng.normal(), rng.normal(), rng.normal()) * scale; }
}  // namespace

TEST(Rotations, SkewIsCrossProduct) {
  sim::Rng rng(1);
  for (int i = 0; i < 100; ++i) {
    const Vec3 a = random_vec(rng, 3.0), b = random_vec(rng, 2.0);
    EXPECT_LT((skew(a) * b - a.cross(b)).norm(), 1e-14);
  }
}

TEST(Rotations, ExpIsOrthonormalAndMatchesFirstOrder) {
  sim::Rng rng(2);
  for (int i = 0; i < 200; ++i) {
    const Vec3 v = random_vec(rng, 1.0);
    const Mat3 R = rot_exp(v);
    EXPECT_LT((R * R.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-15 * 10);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
    EXPECT_LT((R * v - v).norm(), 1e-14);  // the axis is fixed
  }
  const Vec3 small(1e-7, -2e-7, 3e-7);
  EXPECT_LT((rot_exp(small) - (Mat3::Identity() + skew(small))).cwiseAbs().maxCoeff(), 1e-13);
}

TEST(Rotations, ExpDerivativeAtZeroIsMinusSkewOfVector) {
  // d/dtheta [rot_exp(theta) w] at theta = 0 equals -Phi(w): the basis of G in eq. (1).
  const Vec3 w(0.3, -0.5, 0.8);
  const auto f = [&](const Vec3& th) -> Vec3 { return rot_exp(th) * w; };
  const auto J = synth::numeric_jacobian<3>(f, Vec3::Zero(), 1e-6);
  EXPECT_LT(synth::relative_error(J, Mat3(-skew(w))), 1e-9);
}

TEST(Rotations, LogInvertsExpOverTheWholeRange) {
  sim::Rng rng(3);
  for (int i = 0; i < 2000; ++i) {
    Vec3 axis = random_vec(rng, 1.0).normalized();
    // Include tiny angles, ordinary ones and angles close to pi.
    const double angle = (i % 4 == 0) ? 1e-9 * rng.uniform() : (i % 4 == 1) ? kPi - 1e-6 * rng.uniform()
                                                                            : rng.uniform(0.0, kPi);
    const Vec3 v = angle * axis;
    const Vec3 back = rot_log(rot_exp(v));
    EXPECT_LT((rot_exp(back) - rot_exp(v)).cwiseAbs().maxCoeff(), 1e-9) << "angle " << angle;
    if (angle < kPi - 1e-3) {
      EXPECT_LT((back - v).norm(), 1e-12 + 1e-12 * angle) << "angle " << angle;
    }
  }
}

TEST(Rotations, QuaternionConventionMatchesDcm) {
  sim::Rng rng(4);
  for (int i = 0; i < 100; ++i) {
    Quat q(rng.normal(), rng.normal(), rng.normal(), rng.normal());
    q.normalize();
    const Result<Mat3> C = dcm_from_quaternion(q);
    ASSERT_TRUE(C.ok());
    const Vec3 v = random_vec(rng, 1.0);
    EXPECT_LT((C.value * v - q * v).norm(), 1e-14);  // v_A = q_AB v_B q_AB*
    const Quat back = quaternion_from_dcm(C.value);
    EXPECT_GE(back.w(), 0.0);
    EXPECT_LT(std::min((back.coeffs() - q.coeffs()).norm(), (back.coeffs() + q.coeffs()).norm()), 1e-14);
  }
  // A rotation of +90 deg about z maps x to y.
  const Quat qz(Eigen::AngleAxisd(kPi / 2, Vec3::UnitZ()));
  EXPECT_LT((dcm_from_quaternion(qz).value * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-15);
  EXPECT_LT((rot_exp(Vec3(0, 0, kPi / 2)) - dcm_from_quaternion(qz).value).norm(), 1e-15);
}

TEST(Rotations, QuaternionRejectsNonUnitAndNonFinite) {
  const Quat bad(1.001, 0.0, 0.0, 0.0);
  EXPECT_EQ(dcm_from_quaternion(bad).status, Status::kNonUnitQuaternion);
  const Quat zero(0.0, 0.0, 0.0, 0.0);
  EXPECT_EQ(dcm_from_quaternion(zero).status, Status::kNonUnitQuaternion);
  const Quat nan(std::nan(""), 0.0, 0.0, 1.0);
  EXPECT_EQ(dcm_from_quaternion(nan).status, Status::kNonFinite);
  const Quat inf(INFINITY, 0.0, 0.0, 1.0);
  EXPECT_EQ(dcm_from_quaternion(inf).status, Status::kNonFinite);
  const Quat near_unit(1.0 + 5e-7, 0.0, 0.0, 0.0);
  EXPECT_TRUE(dcm_from_quaternion(near_unit).ok());
}

TEST(Rotations, OrthonormalizeRemovesDrift) {
  sim::Rng rng(5);
  for (int i = 0; i < 100; ++i) {
    const Mat3 R = rot_exp(random_vec(rng, 1.0));
    Mat3 noisy = R;
    for (int k = 0; k < 9; ++k) noisy.data()[k] += 1e-6 * rng.normal();
    const Mat3 O = orthonormalize(noisy);
    EXPECT_LT((O * O.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff(), 2e-16 * 10);
    EXPECT_NEAR(O.determinant(), 1.0, 1e-14);
    EXPECT_LT((O - R).cwiseAbs().maxCoeff(), 1e-5);
  }
}

TEST(Rotations, SlerpEndpointsExactAndConstantRate) {
  const Quat q0(Eigen::AngleAxisd(0.2, Vec3(1, 2, 3).normalized()));
  const Vec3 w(0.01, -0.02, 0.015);  // rad per unit u, body frame
  const Quat q1 = q0 * Quat(rot_exp(w));
  EXPECT_EQ(slerp(q0, q1, 0.0).coeffs(), q0.coeffs());
  EXPECT_EQ(slerp(q0, q1, 1.0).coeffs(), q1.coeffs());
  for (double u : {0.1, 0.25, 0.5, 0.9}) {
    const Quat expect = q0 * Quat(rot_exp(u * w));
    const Quat got = slerp(q0, q1, u);
    EXPECT_LT(std::abs(std::abs(got.coeffs().dot(expect.coeffs())) - 1.0), 1e-15);
    EXPECT_LT(std::min((got.coeffs() - expect.coeffs()).norm(), (got.coeffs() + expect.coeffs()).norm()), 1e-14);
  }
  // Short arc when the second quaternion has the opposite sign.
  Quat q1n = q1;
  q1n.coeffs() = -q1.coeffs();
  const Quat mid = slerp(q0, q1n, 0.5), mid_ref = slerp(q0, q1, 0.5);
  EXPECT_LT(std::min((mid.coeffs() - mid_ref.coeffs()).norm(), (mid.coeffs() + mid_ref.coeffs()).norm()), 1e-14);
}
