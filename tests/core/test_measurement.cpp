#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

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

namespace {

// One sighting with every input the nuisance states stand for: the tracker
// attitude C_JE, the spacecraft R_J (GPS), the marker r_J (catalogue), the model
// camera (its focal length f*) and the centroid (x, y). The residual z is
// recomputed from them as the flight code does (line_of_sight, then
// known_marker_rows), so a finite difference perturbs the measured input itself.
struct SightingInputs {
  Mat3 C_JE;
  Mat3 C_EK;
  Vec3 R_J;
  Vec3 r_J;
  CameraModel camera;
  Vec2 p;

  Vec3 e_K() const { return line_of_sight(camera, p.x(), p.y()).value; }
  Vec3 p_K() const { return Vec3(p.x(), p.y(), camera.focal_length_m); }
  KnownMarkerRows rows() const { return known_marker_rows(C_JE, C_EK, e_K(), R_J, r_J).value; }
  Vec3 z() const { return rows().z; }
  template <int Rows>
  KnownMarkerSensitivities<Rows> sensitivities(const Eigen::Matrix<double, 3, Rows>& B) const {
    const auto s = known_marker_sensitivities<Rows>(B, C_JE, C_EK, e_K(), p_K(), R_J, r_J);
    EXPECT_TRUE(s.ok());
    return s.value;
  }
};

// A sighting through a C_EK that is neither the truth (z is not zero) nor E3
// (no special structure).
SightingInputs sighting(const synth::SyntheticScene& s, int i, int m) {
  const Vec2 p = synth::centroid(s, i, m);
  return SightingInputs{s.images[i].C_JE, rot_exp(Vec3(0.01, -0.02, 0.005)), s.images[i].R_J, s.markers[m],
                        s.camera, p};
}

}  // namespace

// Every column of known_marker_sensitivities against central differences of z,
// each perturbing one measured input. A central difference errs by about
// h^2/6 |d3z| (truncation) plus eps |z|/h (rounding, eps = 2.2e-16, |z| <= 1 per
// component); each step below keeps both under ~1e-9 of the column, and 1e-7 is
// asserted. A wrong sign or factor shows as a relative error of order 1.
TEST(Measurement, KnownMarkerSensitivitiesMatchFiniteDifferences) {
  const auto scene = make_scene(kTheta);
  for (int i : {0, 4, 11}) {
    for (int m = 0; m < 2; ++m) {
      const SightingInputs in = sighting(scene, i, m);
      const KnownMarkerSensitivities<3> sens = in.sensitivities<3>(Mat3::Identity());

      // Tracker error eps, C_JE(measured) = C_JE(true) rot_exp(eps), a rotation in E.
      // h = 1e-6 rad: truncation ~2e-13, rounding ~2e-10.
      const auto tracker = [&](const Vec3& eps) {
        SightingInputs x = in;
        x.C_JE = in.C_JE * rot_exp(eps);
        return x.z();
      };
      EXPECT_LT(relative_error(numeric_jacobian<3>(tracker, Vec3::Zero(), 1e-6), sens.tracker), 1e-7) << i;
      // It is -G: the tracker error turns e* as theta turns the truth, so it enters z with the opposite sign.
      EXPECT_EQ(sens.tracker, Mat3(-in.rows().H));

      // GPS error g = R_J(measured) - R_J(true). Range L ~ 700 km, h = 10 m:
      // truncation (h/L)^2 ~ 2e-10; the column is ~1/L per m, rounding eps L/(2h) ~ 8e-12.
      const auto gps = [&](const Vec3& g) {
        SightingInputs x = in;
        x.R_J = in.R_J + g;
        return x.z();
      };
      EXPECT_LT(relative_error(numeric_jacobian<3>(gps, Vec3::Zero(), 10.0), sens.spacecraft), 1e-7) << i;

      // Catalogue error c = r_J(catalogue) - r_J(true), the same step.
      const auto catalogue = [&](const Vec3& c) {
        SightingInputs x = in;
        x.r_J = in.r_J + c;
        return x.z();
      };
      EXPECT_LT(relative_error(numeric_jacobian<3>(catalogue, Vec3::Zero(), 10.0), sens.marker), 1e-7) << i;

      // Focal-scale error s: the model focal length is f* = f (1 + s). The column
      // is ~|x|/f ~ 1e-2 and z varies on the scale 1 in s: with h = 3e-5
      // truncation ~h^2 = 1e-9 relative, rounding eps / (2 h 1e-2) ~ 4e-10.
      const auto focal = [&](double s) {
        SightingInputs x = in;
        x.camera.focal_length_m = in.camera.focal_length_m * (1.0 + s);
        return x.z();
      };
      const double h_f = 3e-5;
      const Vec3 fd_focal = (focal(h_f) - focal(-h_f)) / (2.0 * h_f);
      EXPECT_LT(relative_error(fd_focal, sens.focal_scale), 1e-7) << i;

      // Centroid reading error (dx, dy), h = 1e-6 m (a tenth of a pixel): the
      // column is ~1/f per m, truncation (h/f)^2 ~ 3e-14, rounding eps f/(2h) ~ 7e-10.
      const auto centroid = [&](const Vec3& d) {
        SightingInputs x = in;
        x.p = in.p + d.head<2>();
        return x.z();
      };
      const Eigen::Matrix<double, 3, 2> fd_centroid = numeric_jacobian<3>(centroid, Vec3::Zero(), 1e-6).leftCols<2>();
      EXPECT_LT(relative_error(fd_centroid, sens.centroid), 1e-7) << i;

      // On a tangent basis (the ground batch's rows) they are B^T times these.
      const Eigen::Matrix<double, 3, 2> B = tangent_basis(in.z() + in.rows().e_model_J);
      const KnownMarkerSensitivities<2> sb = in.sensitivities<2>(B);
      using M23 = Eigen::Matrix<double, 2, 3>;
      EXPECT_LT(relative_error(sb.tracker, M23(B.transpose() * sens.tracker)), 1e-14);
      EXPECT_LT(relative_error(sb.spacecraft, M23(B.transpose() * sens.spacecraft)), 1e-14);
      EXPECT_LT(relative_error(sb.marker, M23(B.transpose() * sens.marker)), 1e-14);
      EXPECT_LT(relative_error(sb.focal_scale, Vec2(B.transpose() * sens.focal_scale)), 1e-14);
      EXPECT_LT(relative_error(sb.centroid, Eigen::Matrix2d(B.transpose() * sens.centroid)), 1e-14);
    }
  }
}

TEST(Measurement, KnownMarkerSensitivitiesRejectBadInput) {
  const auto scene = make_scene(kTheta);
  const SightingInputs in = sighting(scene, 3, 1);
  const Mat3 E3 = Mat3::Identity();
  EXPECT_TRUE(known_marker_sensitivities<3>(E3, in.C_JE, in.C_EK, in.e_K(), in.p_K(), in.R_J, in.r_J).ok());
  EXPECT_EQ(known_marker_sensitivities<3>(E3, in.C_JE, in.C_EK, in.e_K(), in.p_K(), in.r_J, in.r_J).status,
            Status::kZeroVector);
  EXPECT_EQ(known_marker_sensitivities<3>(E3, in.C_JE, in.C_EK, in.e_K(), Vec3::Zero(), in.R_J, in.r_J).status,
            Status::kZeroVector);
  Mat3 bad = in.C_JE;
  bad(0, 2) = std::nan("");
  EXPECT_EQ(known_marker_sensitivities<3>(E3, bad, in.C_EK, in.e_K(), in.p_K(), in.R_J, in.r_J).status,
            Status::kNonFinite);
  EXPECT_EQ(
      known_marker_sensitivities<3>(E3, in.C_JE, in.C_EK, in.e_K(), in.p_K(), Vec3(INFINITY, 0, 0), in.r_J).status,
      Status::kNonFinite);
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
    // Init-captures: clang 14 cannot capture a structured binding.
    const auto f = [&, i = i, j = j](const Vec3& th) -> Vec3 {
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

// Two lines are refused by the closed form of S^T S's smallest eigenvalue,
// more lines by the eigen solver; both must draw the line where the solver
// does (angles within 1e-6 of the threshold's are left out: rounding).
TEST(Measurement, NearParallelLinesAreRefusedWhereTheEigenSolverSaysSo) {
  const double threshold_angle = std::acos(1.0 - kMinTriangulationEigenvalue);
  const Vec3 a = Vec3(0.3, -0.2, 0.93).normalized();
  const Vec3 axis = a.cross(Vec3::UnitX()).normalized();
  int refused = 0;
  int accepted = 0;
  for (int i = -40; i <= 40; ++i) {
    const double angle = threshold_angle * std::pow(1.02, i);
    if (std::abs(angle / threshold_angle - 1.0) < 1e-6) continue;
    for (const double sign : {1.0, -1.0}) {  // near-parallel and near-antiparallel directions
      const Vec3 b = sign * (Eigen::AngleAxisd(angle, axis) * a);
      LineOfSight l[3] = {{Vec3(7.0e6, 0.0, 0.0), a, Mat3::Zero()}, {Vec3(7.0e6, 1.0e5, 0.0), b, Mat3::Zero()},
                          {Vec3(7.0e6, 2.0e5, 0.0), a, Mat3::Zero()}};
      Mat3 A = 2.0 * Mat3::Identity() - a * a.transpose() - b * b.transpose();
      const double solver = Eigen::SelfAdjointEigenSolver<Mat3>(A, Eigen::EigenvaluesOnly).eigenvalues()(0);
      const Status expected = solver > kMinTriangulationEigenvalue ? Status::kOk : Status::kSingularGeometry;
      EXPECT_EQ(triangulate(l, 2).status, expected) << angle;
      (expected == Status::kOk ? accepted : refused) += 1;
      A += Mat3::Identity() - a * a.transpose();  // a third line along the first: the solver's path
      const double solver3 = Eigen::SelfAdjointEigenSolver<Mat3>(A, Eigen::EigenvaluesOnly).eigenvalues()(0);
      EXPECT_EQ(triangulate(l, 3).status, solver3 > kMinTriangulationEigenvalue ? Status::kOk : Status::kSingularGeometry);
    }
  }
  EXPECT_GT(refused, 40);  // the sweep crosses the threshold
  EXPECT_GT(accepted, 40);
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
