#include "calib/core/measurement.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "calib/core/rotations.hpp"

namespace calib {

namespace {
constexpr double kMinNorm = 1e-12;

bool finite(const LineOfSight& l) { return l.R_J.allFinite() && l.e_J.allFinite() && l.G.allFinite(); }

// e*_E = C_EK e_K: the model line of sight in E, whose G both the rows and the
// tracker sensitivity use.
Vec3 model_direction_E(const Mat3& C_EK, const Vec3& e_K) { return C_EK * e_K.normalized(); }
}  // namespace

Mat3 los_jacobian(const Mat3& C_JE, const Vec3& e_E) { return -C_JE * skew(e_E); }

Eigen::Matrix<double, 3, 2> tangent_basis(const Vec3& e) {
  // Cross with the axis least aligned with e: never near-parallel.
  const Vec3 a = e.cwiseAbs();
  const int k = (a.x() <= a.y() && a.x() <= a.z()) ? 0 : (a.y() <= a.z() ? 1 : 2);
  const Vec3 b1 = e.cross(Vec3::Unit(k)).normalized();
  Eigen::Matrix<double, 3, 2> B;
  B.col(0) = b1;
  B.col(1) = e.cross(b1);
  return B;
}

Result<Vec3> direction_to_spacecraft(const Vec3& R_J, const Vec3& r_J) {
  if (!R_J.allFinite() || !r_J.allFinite()) return Result<Vec3>::failure(Status::kNonFinite);
  const Vec3 d = R_J - r_J;
  const double n = d.norm();
  if (!(n > kMinNorm * std::max(1.0, R_J.norm()))) return Result<Vec3>::failure(Status::kZeroVector);
  return Result<Vec3>::success(d / n);
}

Result<KnownMarkerRows> known_marker_rows(const Mat3& C_JE, const Mat3& C_EK, const Vec3& e_K,
                                          const Vec3& R_J, const Vec3& r_J) {
  if (!C_JE.allFinite() || !C_EK.allFinite() || !e_K.allFinite()) {
    return Result<KnownMarkerRows>::failure(Status::kNonFinite);
  }
  if (!(e_K.norm() > kMinNorm)) return Result<KnownMarkerRows>::failure(Status::kZeroVector);
  const Result<Vec3> e_J = direction_to_spacecraft(R_J, r_J);
  if (!e_J.ok()) return Result<KnownMarkerRows>::failure(e_J.status);
  const Vec3 e_E = model_direction_E(C_EK, e_K);
  KnownMarkerRows rows;
  rows.e_model_J = C_JE * e_E;
  rows.z = e_J.value - rows.e_model_J;
  rows.H = los_jacobian(C_JE, e_E);
  return Result<KnownMarkerRows>::success(rows);
}

template <int Rows>
Result<KnownMarkerSensitivities<Rows>> known_marker_sensitivities(const Eigen::Matrix<double, 3, Rows>& B,
                                                                  const Mat3& C_JE, const Mat3& C_EK,
                                                                  const Vec3& e_K, const Vec3& p_K,
                                                                  const Vec3& R_J, const Vec3& r_J) {
  using R = Result<KnownMarkerSensitivities<Rows>>;
  if (!B.allFinite() || !C_JE.allFinite() || !C_EK.allFinite() || !e_K.allFinite() || !p_K.allFinite()) {
    return R::failure(Status::kNonFinite);
  }
  if (!(e_K.norm() > kMinNorm) || !(p_K.norm() > kMinNorm)) return R::failure(Status::kZeroVector);
  const Result<Vec3> e_J = direction_to_spacecraft(R_J, r_J);
  if (!e_J.ok()) return R::failure(e_J.status);
  KnownMarkerSensitivities<Rows> out;
  const Eigen::Matrix<double, Rows, 3> BG = B.transpose() * los_jacobian(C_JE, model_direction_E(C_EK, e_K));
  out.tracker = -BG;
  const Vec3 los = R_J - r_J;
  out.spacecraft = B.transpose() * (Mat3::Identity() - e_J.value * e_J.value.transpose()) / los.norm();
  out.marker = -out.spacecraft;
  const Mat3 de_dp = (Mat3::Identity() - e_K * e_K.transpose()) / p_K.norm();
  const Eigen::Matrix<double, Rows, 3> M = B.transpose() * C_JE * C_EK * de_dp;
  out.focal_scale = -(M.col(2) * p_K.z());
  out.centroid = -M.template leftCols<2>();
  return R::success(out);
}

template Result<KnownMarkerSensitivities<2>> known_marker_sensitivities<2>(const Eigen::Matrix<double, 3, 2>&,
                                                                           const Mat3&, const Mat3&, const Vec3&,
                                                                           const Vec3&, const Vec3&, const Vec3&);
template Result<KnownMarkerSensitivities<3>> known_marker_sensitivities<3>(const Mat3&, const Mat3&, const Mat3&,
                                                                           const Vec3&, const Vec3&, const Vec3&,
                                                                           const Vec3&);

namespace {

// The normal matrix of eq. (2), A = S^T S = sum (E3 - e_k e_k^T), with the
// checks every triangulation needs; `each(k, e)` sees every unit direction.
template <class Each>
Status normal_matrix(const LineOfSight* lines, int n, Mat3& A, Each&& each) {
  if (lines == nullptr || n < 2 || n > kMaxLinesOfSight) return Status::kBadParameter;
  A = Mat3::Zero();
  Vec3 first;
  double smallest_eigenvalue = 0.0;
  for (int k = 0; k < n; ++k) {
    const LineOfSight& l = lines[k];
    if (!finite(l)) return Status::kNonFinite;
    const double en = l.e_J.norm();
    if (!(en > kMinNorm)) return Status::kZeroVector;
    // Phi(e)^T Phi(e) = |e|^2 E3 - e e^T, for the unit direction.
    const Vec3 e = l.e_J / en;
    A += Mat3::Identity() - e * e.transpose();
    each(k, e);
    // Two lines (every tie point): A = 2 E3 - a a^T - b b^T has the eigenvalues
    // 1 - |a.b|, 1 + |a.b| and 2, and 1 - |a.b| = min(|a - b|^2, |a + b|^2) / 2
    // without the cancellation; the iterative solver was 10 % of Tables 1-2.
    if (k == 0) first = e;
    if (n == 2 && k == 1) smallest_eigenvalue = 0.5 * std::min((first - e).squaredNorm(), (first + e).squaredNorm());
  }
  if (n > 2) smallest_eigenvalue = Eigen::SelfAdjointEigenSolver<Mat3>(A, Eigen::EigenvaluesOnly).eigenvalues()(0);
  if (!(smallest_eigenvalue > kMinTriangulationEigenvalue)) return Status::kSingularGeometry;
  return Status::kOk;
}

}  // namespace

Result<Vec3> triangulate(const LineOfSight* lines, int n) {
  Mat3 A;
  Vec3 c = Vec3::Zero();
  const Status s = normal_matrix(lines, n, A, [&](int k, const Vec3& e) {
    c += (Mat3::Identity() - e * e.transpose()) * lines[k].R_J;
  });
  if (s != Status::kOk) return Result<Vec3>::failure(s);
  return Result<Vec3>::success(A.ldlt().solve(c));
}

Result<Mat3> triangulation_sensitivity(const LineOfSight* lines, int n, const Vec3& r_star) {
  if (!r_star.allFinite()) return Result<Mat3>::failure(Status::kNonFinite);
  Mat3 A;
  Mat3 B = Mat3::Zero();
  const Status s = normal_matrix(lines, n, A, [&](int k, const Vec3& e) {
    const Vec3 d = lines[k].R_J - r_star;
    // d/dtheta of (E3 - e e^T) d with de = G dtheta: -(e.d) G - e (d^T G).
    B += e.dot(d) * lines[k].G + e * (d.transpose() * lines[k].G);
  });
  if (s != Status::kOk) return Result<Mat3>::failure(s);
  return Result<Mat3>::success(-A.ldlt().solve(B));
}

Result<TiePointRows> tie_point_rows(const LineOfSight& a1, const LineOfSight& a2,
                                    const LineOfSight& b1, const LineOfSight& b2) {
  const LineOfSight a[2] = {a1, a2};
  const LineOfSight b[2] = {b1, b2};
  const Result<Vec3> ra = triangulate(a, 2);
  if (!ra.ok()) return Result<TiePointRows>::failure(ra.status);
  const Result<Vec3> rb = triangulate(b, 2);
  if (!rb.ok()) return Result<TiePointRows>::failure(rb.status);
  const Result<Mat3> pa = triangulation_sensitivity(a, 2, ra.value);
  if (!pa.ok()) return Result<TiePointRows>::failure(pa.status);
  const Result<Mat3> pb = triangulation_sensitivity(b, 2, rb.value);
  if (!pb.ok()) return Result<TiePointRows>::failure(pb.status);
  return Result<TiePointRows>::success(TiePointRows{ra.value - rb.value, pb.value - pa.value});
}

Result<ScalarRow> coplanarity_row(const LineOfSight& i, const LineOfSight& j) {
  if (!finite(i) || !finite(j)) return Result<ScalarRow>::failure(Status::kNonFinite);
  if (!(i.e_J.norm() > kMinNorm) || !(j.e_J.norm() > kMinNorm)) {
    return Result<ScalarRow>::failure(Status::kZeroVector);
  }
  const Vec3 base = i.R_J - j.R_J;
  if (!(base.norm() > kMinNorm * std::max(1.0, i.R_J.norm()))) {
    return Result<ScalarRow>::failure(Status::kZeroVector);
  }
  ScalarRow row;
  row.z = base.dot(i.e_J.cross(j.e_J));
  row.h = (base.transpose() * (skew(j.e_J) * i.G - skew(i.e_J) * j.G)).transpose();
  return Result<ScalarRow>::success(row);
}

}  // namespace calib
