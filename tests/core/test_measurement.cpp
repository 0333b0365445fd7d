#include <gtest/gtest.h>

#include <cmath>

#include "calib/core/measurement.hpp"
#include "calib/core/rotations.hpp"
#include "fd.hpp"
#include "synthetic.hpp"

using namespace calib;
using calib::synth::make_scene;
using calib::synth::numeric_jacobian;
using calib::synth::relative_error;

namespace {

const Vec3 kTheta(10 * kRadPerArcmin, -7 * kRadPerArcmin, 15 * kRadPerArcmin);

// Model line of sight of marker m in image i: e_E from the centroid through the
// model C_EK rotated by theta (theta = 0: the model itself).
Vec3 model_e_E(const synth::SyntheticScene& s, int i, int m, const Mat3& C_EK_model, const Vec3& theta) {
  const Vec2 p = synth::centroid(s, i, m);
  const Vec3 e_K = line_of_sight(s.camera, p.x(), p.y()).value;
  return rot_exp(theta) * C_EK_model * e_K;
}

LineOfSight make_los(const synth::SyntheticScene& s, int i, int m, const Mat3& C_EK_model,
                     const Vec3& theta = Vec3::Zero()) {
  const Vec3 e_E = model_e_E(s, i, m, C_EK_model, theta);
  return LineOfSight{s.images[i].R_J, s.images[i].C_JE * e_E, los_jacobian(s.images[i].C_JE, e_E)};
}

}  // namespace

TEST(Measurement, GMatchesFiniteDifferences) {
  const auto s = make_scene(kTheta);
  for (int i : {0, 5, 11}) {
    const Vec3 e_E = model_e_E(s, i, 1, Mat3::Identity(), Vec3::Zero());
    const Mat3& C_JE = s.images[i].C_JE;
    const auto f = [&](const Vec3& th) -> Vec3 { return C_JE * rot_exp(th) * e_E; };
    EXPECT_LT(relative_error(numeric_jacobian<3>(f, Vec3::Zero(), 1e-6), los_jacobian(C_JE, e_E)), 1e-9);
    // G is orthogonal to e: the three rows of (10) have rank 2.
    EXPECT_LT(std::abs((C_JE * e_E).dot(los_jacobian(C_JE, e_E) * Vec3(1, 2, 3))), 1e-14);
  }
}

TEST(Measurement, KnownMarkerResidualVanishesAtTruthAndIsLinearNearIt) {
  const auto s = make_scene(kTheta);
  for (int i = 0; i < 12; ++i) {
    for (int m = 0; m < 2; ++m) {
      const Vec2 p = synth::centroid(s, i, m);
      const Vec3 e_K = line_of_sight(s.camera, p.x(), p.y()).value;
      const auto at_truth = known_marker_rows(s.images[i].C_JE, s.C_EK_true, e_K, s.images[i].R_J, s.markers[m]);
      ASSERT_TRUE(at_truth.ok());
      EXPECT_LT(at_truth.value.z.norm(), 1e-15 * 20);
      // At the model C*_EK = E3 the residual is G theta to first order (eq. 10).
      const auto at_model = known_marker_rows(s.images[i].C_JE, Mat3::Identity(), e_K, s.images[i].R_J, s.markers[m]);
      ASSERT_TRUE(at_model.ok());
      const double lin_err = (at_model.value.z - at_model.value.H * kTheta).norm();
      EXPECT_LT(lin_err, 2.0 * kTheta.squaredNorm());  // second-order remainder only
      // The residual's Jacobian with respect to the model rotation is -G.
      const auto f = [&](const Vec3& th) -> Vec3 {
        return known_marker_rows(s.images[i].C_JE, rot_exp(th), e_K, s.images[i].R_J, s.markers[m]).value.z;
      };
      EXPECT_LT(relative_error(numeric_jacobian<3>(f, Vec3::Zero(), 1e-6), Mat3(-at_model.value.H)), 1e-8);
    }
  }
}

TEST(Measurement, TriangulationIsExactForIntersectingRays) {
  const auto s = make_scene(kTheta);
  for (int m = 0; m < 2; ++m) {
    const LineOfSight lines[2] = {make_los(s, 0, m, s.C_EK_true), make_los(s, 11, m, s.C_EK_true)};
    const Result<Vec3> r = triangulate(lines, 2);
    ASSERT_TRUE(r.ok());
    EXPECT_LT((r.value - s.markers[m]).norm(), 1e-6);
  }
}

TEST(Measurement, PsiMatchesFiniteDifferencesForIntersectingRays) {
  // Rays through the true C_EK intersect: the method.md form and the exact form agree.
  const auto s = make_scene(kTheta);
  for (auto [i, j] : {std::pair{0, 6}, std::pair{2, 9}, std::pair{5, 6}}) {
    const auto f = [&](const Vec3& th) -> Vec3 {
      const LineOfSight l[2] = {make_los(s, i, 0, s.C_EK_true, th), make_los(s, j, 0, s.C_EK_true, th)};
      return triangulate(l, 2).value;
    };
    const LineOfSight l[2] = {make_los(s, i, 0, s.C_EK_true), make_los(s, j, 0, s.C_EK_true)};
    const Vec3 r = triangulate(l, 2).value;
    const Result<Mat3> psi = triangulation_sensitivity(l, 2, r);
    ASSERT_TRUE(psi.ok());
    const Mat3 fd = numeric_jacobian<3>(f, Vec3::Zero(), 1e-7);
    EXPECT_LT(relative_error(fd, psi.value), 1e-6) << i << "," << j;
    // method.md's form -(S^T S)^-1 S^T [Phi(R_k - r*) G_k].
    Mat3 A = Mat3::Zero(), B = Mat3::Zero();
    for (const auto& lk : l) {
      A += skew(lk.e_J).transpose() * skew(lk.e_J);
      B += skew(lk.e_J).transpose() * skew(lk.R_J - r) * lk.G;
    }
    EXPECT_LT(relative_error(Mat3(-A.inverse() * B), psi.value), 1e-6);
  }
}

TEST(Measurement, PsiIsTheExactDerivativeForSkewRays) {
  // Rays built with the misaligned model miss each other by kilometres.
  const auto s = make_scene(kTheta);
  const LineOfSight l[2] = {make_los(s, 1, 1, Mat3::Identity()), make_los(s, 8, 1, Mat3::Identity())};
  const Vec3 r = triangulate(l, 2).value;
  const auto f = [&](const Vec3& th) -> Vec3 {
    const LineOfSight lt[2] = {make_los(s, 1, 1, Mat3::Identity(), th), make_los(s, 8, 1, Mat3::Identity(), th)};
    return triangulate(lt, 2).value;
  };
  const Mat3 fd = numeric_jacobian<3>(f, Vec3::Zero(), 1e-7);
  EXPECT_LT(relative_error(fd, triangulation_sensitivity(l, 2, r).value), 1e-6);
}

TEST(Measurement, TiePointRowsMatchFiniteDifferencesAndVanishAtTruth) {
  const auto s = make_scene(kTheta);
  const auto rows_at = [&](const Mat3& C, const Vec3& th) {
    return tie_point_rows(make_los(s, 0, 0, C, th), make_los(s, 6, 0, C, th), make_los(s, 0, 0, C, th),
                          make_los(s, 12 - 1 - 0, 0, C, th));
  };
  const auto truth = rows_at(s.C_EK_true, Vec3::Zero());
  ASSERT_TRUE(truth.ok());
  EXPECT_LT(truth.value.z.norm(), 1e-6);  // both triangulations hit the marker
  const auto model = rows_at(Mat3::Identity(), Vec3::Zero());
  ASSERT_TRUE(model.ok());
  // z = H theta: H = -d(r* - r**)/dtheta.
  const auto f = [&](const Vec3& th) -> Vec3 { return rows_at(Mat3::Identity(), th).value.z; };
  EXPECT_LT(relative_error(numeric_jacobian<3>(f, Vec3::Zero(), 1e-7), Mat3(-model.value.H)), 1e-6);
  // And to first order the model residual predicts theta.
  EXPECT_LT((model.value.z - model.value.H * kTheta).norm(), 0.05 * model.value.z.norm());
}

TEST(Measurement, CoplanarityRowMatchesFiniteDifferencesAndVanishesAtTruth) {
  const auto s = make_scene(kTheta);
  for (int i = 0; i < 6; ++i) {
    const int j = 11 - i;  // the paper's pair (i, 13 - i), 1-based
    const auto truth = coplanarity_row(make_los(s, i, 0, s.C_EK_true), make_los(s, j, 0, s.C_EK_true));
    ASSERT_TRUE(truth.ok());
    const double scale = (s.images[i].R_J - s.images[j].R_J).norm();
    EXPECT_LT(std::abs(truth.value.z) / scale, 1e-13);
    const auto model = coplanarity_row(make_los(s, i, 0, Mat3::Identity()), make_los(s, j, 0, Mat3::Identity()));
    ASSERT_TRUE(model.ok());
    const auto f = [&](const Vec3& th) -> Eigen::Matrix<double, 1, 1> {
      Eigen::Matrix<double, 1, 1> v;
      v(0) = coplanarity_row(make_los(s, i, 0, Mat3::Identity(), th), make_los(s, j, 0, Mat3::Identity(), th)).value.z;
      return v;
    };
    const Eigen::Matrix<double, 1, 3> fd = numeric_jacobian<1>(f, Vec3::Zero(), 1e-7);
    EXPECT_LT(relative_error(fd, Eigen::Matrix<double, 1, 3>(-model.value.h.transpose())), 1e-6) << i;
  }
}

TEST(Measurement, RejectsBadInput) {
  const auto s = make_scene(kTheta);
  const LineOfSight a = make_los(s, 0, 0, Mat3::Identity());
  LineOfSight parallel[2] = {a, a};
  parallel[1].R_J += 1000.0 * a.e_J;  // same line
  EXPECT_EQ(triangulate(parallel, 2).status, Status::kSingularGeometry);
  EXPECT_EQ(triangulation_sensitivity(parallel, 2, a.R_J).status, Status::kSingularGeometry);
  EXPECT_EQ(triangulate(parallel, 1).status, Status::kBadParameter);
  EXPECT_EQ(triangulate(nullptr, 2).status, Status::kBadParameter);
  LineOfSight zero[2] = {a, make_los(s, 6, 0, Mat3::Identity())};
  zero[1].e_J = Vec3::Zero();
  EXPECT_EQ(triangulate(zero, 2).status, Status::kZeroVector);
  LineOfSight nan[2] = {a, make_los(s, 6, 0, Mat3::Identity())};
  nan[1].R_J.x() = std::nan("");
  EXPECT_EQ(triangulate(nan, 2).status, Status::kNonFinite);
  EXPECT_EQ(coplanarity_row(a, a).status, Status::kZeroVector);  // zero baseline
  EXPECT_EQ(tie_point_rows(a, a, a, a).status, Status::kSingularGeometry);
  EXPECT_EQ(direction_to_spacecraft(s.markers[0], s.markers[0]).status, Status::kZeroVector);
  const Vec3 e_K(0, 0, 1);
  EXPECT_EQ(known_marker_rows(s.images[0].C_JE, Mat3::Identity(), Vec3::Zero(), s.images[0].R_J, s.markers[0]).status,
            Status::kZeroVector);
  EXPECT_EQ(known_marker_rows(s.images[0].C_JE, Mat3::Identity(), e_K, s.markers[0], s.markers[0]).status,
            Status::kZeroVector);
  Mat3 bad = s.images[0].C_JE;
  bad(1, 1) = INFINITY;
  EXPECT_EQ(known_marker_rows(bad, Mat3::Identity(), e_K, s.images[0].R_J, s.markers[0]).status, Status::kNonFinite);
}

TEST(Measurement, TangentBasisIsOrthonormalAndRightHanded) {
  for (const Vec3& e : {Vec3(0, 0, 1), Vec3(1, 0, 0), Vec3(0.6, -0.8, 0), Vec3(1, 1, 1).normalized()}) {
    const auto B = tangent_basis(e);
    EXPECT_NEAR(B.col(0).norm(), 1.0, 1e-15);
    EXPECT_NEAR(B.col(1).norm(), 1.0, 1e-15);
    EXPECT_NEAR(B.col(0).dot(B.col(1)), 0.0, 1e-15);
    EXPECT_NEAR(B.col(0).dot(e), 0.0, 1e-15);
    EXPECT_LT((B.col(0).cross(B.col(1)) - e).norm(), 1e-15);
  }
}
