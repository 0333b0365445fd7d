#include "calib/core/measurement.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "calib/core/pair_angle.hpp"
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

Status PairAngleNoise::validate() const {
  const double v[] = {image_sigma_m, focal_rel_sigma, gps_sigma_m, catalogue_sigma_m};
  for (const double x : v) {
    if (!std::isfinite(x)) return Status::kNonFinite;
    if (x < 0.0) return Status::kBadParameter;
  }
  return Status::kOk;
}

namespace {

// The angle between unit vectors a and b, and the unit tangents at each that
// point towards the other: d psi = -t_a . da - t_b . db for da orthogonal to a
// and db orthogonal to b. False when the two are closer than kMinPairAngleRad.
struct UnitPair {
  double psi{0.0};
  Vec3 t_a{Vec3::Zero()};
  Vec3 t_b{Vec3::Zero()};
};
bool unit_pair(const Vec3& a, const Vec3& b, UnitPair& out) {
  const double s = a.cross(b).norm();
  out.psi = std::atan2(s, a.dot(b));
  if (!(out.psi > kMinPairAngleRad)) return false;  // t_a, t_b stay zero
  out.t_a = (b - a.dot(b) * a) / s;
  out.t_b = (a - a.dot(b) * b) / s;
  return true;
}

}  // namespace

Result<MarkerPairAngle> marker_pair_angle(const CameraModel& camera, const Vec2& centroid_a, const Vec2& centroid_b,
                                          const Vec3& R_J, const Vec3& r_a, const Vec3& r_b,
                                          const PairAngleNoise& noise) {
  using R = Result<MarkerPairAngle>;
  const Status ns = noise.validate();
  if (ns != Status::kOk) return R::failure(ns);
  const Result<Vec3> ka = line_of_sight(camera, centroid_a.x(), centroid_a.y());
  const Result<Vec3> kb = line_of_sight(camera, centroid_b.x(), centroid_b.y());
  if (!ka.ok() || !kb.ok()) return R::failure(ka.ok() ? kb.status : ka.status);
  const Result<Vec3> ja = direction_to_spacecraft(R_J, r_a);
  const Result<Vec3> jb = direction_to_spacecraft(R_J, r_b);
  if (!ja.ok() || !jb.ok()) return R::failure(ja.ok() ? jb.status : ja.status);
  UnitPair k;
  UnitPair j;
  const bool k_ok = unit_pair(ka.value, kb.value, k);
  const bool j_ok = unit_pair(ja.value, jb.value, j);
  // Both sides coincident: nothing to compare. One side only (e.g. a marker
  // reported at its partner's image): a real disagreement, tested with that
  // side's tangents zero and its terms at their bound below.
  if (!k_ok && !j_ok) return R::failure(Status::kZeroVector);
  MarkerPairAngle out;
  out.camera_rad = k.psi;
  out.ground_rad = j.psi;
  out.residual_rad = k.psi - j.psi;
  // Camera side: e = p / |p|, p = (x, y, f*), de = (E3 - e e^T) dp / |p|, and t is
  // orthogonal to e, so d psi_K / dp = -t / |p|.
  const double na = Vec3(centroid_a.x(), centroid_a.y(), camera.focal_length_m).norm();
  const double nb = Vec3(centroid_b.x(), centroid_b.y(), camera.focal_length_m).norm();
  out.centroid_a = -k.t_a.head<2>() / na;
  out.centroid_b = -k.t_b.head<2>() / nb;
  out.focal_scale = -camera.focal_length_m * (k.t_a.z() / na + k.t_b.z() / nb);  // dp_z = f s
  // Ground side: e = (R - r) / rho, de = (E3 - e e^T)(dR - dr) / rho; the
  // residual is minus psi_J.
  const double rho_a = (R_J - r_a).norm();
  const double rho_b = (R_J - r_b).norm();
  out.spacecraft = j.t_a / rho_a + j.t_b / rho_b;
  out.marker_a = -j.t_a / rho_a;
  out.marker_b = -j.t_b / rho_b;
  // A coincident side has no tangent: its centroid (catalogue) terms take their
  // bound |t| = 1, its focal (GPS) term its limit 0 at psi = 0.
  const double c2 = k_ok ? out.centroid_a.squaredNorm() + out.centroid_b.squaredNorm() : 1.0 / (na * na) + 1.0 / (nb * nb);
  const double m2 = j_ok ? out.marker_a.squaredNorm() + out.marker_b.squaredNorm()
                         : 1.0 / (rho_a * rho_a) + 1.0 / (rho_b * rho_b);
  const double var = noise.image_sigma_m * noise.image_sigma_m * c2 +
                     noise.focal_rel_sigma * noise.focal_rel_sigma * out.focal_scale * out.focal_scale +
                     noise.gps_sigma_m * noise.gps_sigma_m * out.spacecraft.squaredNorm() +
                     noise.catalogue_sigma_m * noise.catalogue_sigma_m * m2;
  out.sigma_rad = std::max(std::sqrt(var), kPairAngleSigmaFloorRad);
  return R::success(out);
}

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
