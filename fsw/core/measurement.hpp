#pragma once
// Measurement models of the calibration (method.md sections 2-4). theta is the
// small rotation, in frame E, that takes the model C*_EK to the true C_EK:
//   C_EK = [E3 + Phi(theta)] C*_EK.
// Every Jacobian here has a finite-difference test in tests/core.
#include "calib/core/status.hpp"
#include "calib/core/types.hpp"

namespace calib {

// Eq. (1): e_J = e*_J + G theta with G = -C_JE Phi(e*_E).
Mat3 los_jacobian(const Mat3& C_JE, const Vec3& e_E);

// Two unit vectors spanning the plane orthogonal to the unit vector e (columns),
// a right-handed set with e. The rank-2 rows of (10) live in that plane.
Eigen::Matrix<double, 3, 2> tangent_basis(const Vec3& e);

// Unit vector from a ground point r_J to the spacecraft R_J (both in J).
Result<Vec3> direction_to_spacecraft(const Vec3& R_J, const Vec3& r_J);

// The three scalar rows of eq. (10) (or (11) when C_EK is the current estimate):
//   z = e_J - e*_J,  e*_J = C_JE C_EK e_K,  H = G.
// z = H theta (+ noise) where theta is the rotation from C_EK to the truth.
struct KnownMarkerRows {
  Vec3 z;
  Mat3 H;
  Vec3 e_model_J;  // e*_J
};
Result<KnownMarkerRows> known_marker_rows(const Mat3& C_JE, const Mat3& C_EK, const Vec3& e_K,
                                          const Vec3& R_J, const Vec3& r_J);

// Sensitivities of the rows B^T z of known_marker_rows() to the errors of the
// data they are made of: the nuisance states of the onboard filter and the
// shared errors the weighted batch puts into its covariance. Every error is
// "measured minus true" and every column is d(B^T z)/d(measured input), so that
//   B^T z = B^T H theta + tracker eps + spacecraft g + marker c + focal_scale s
//           + centroid (dx, dy) + (higher order):
//   eps  tracker attitude error, a rotation in E: C_JE(measured) = C_JE(true) rot_exp(eps).
//        It turns e*_J = C_JE C_EK e_K by G eps, as theta turns the truth (G =
//        los_jacobian, eq. 1), so z moves by -G eps: column -B^T G.
//   g    GPS error, R_J(measured) - R_J(true): de_J/dR_J = (E3 - e_J e_J^T)/|R_J - r_J| = J,
//        column +B^T J.
//   c    catalogue error, r_J(catalogue) - r_J(true): column -B^T J.
//   s    focal-length scale error of the model, f* = f (1 + s), i.e. s = f*/f - 1:
//        e_K is built from p_K = (x, y, f*), de_K/dp = (E3 - e_K e_K^T)/|p_K|, so
//        e*_J moves by C_JE C_EK (de_K/dp)_z f s (f = f* to first order):
//        column -B^T C_JE C_EK (de_K/dp)_z f*.
//   dx, dy  centroid reading error, measured minus true: e*_J moves by
//        C_JE C_EK (de_K/dp)_{x,y} (dx, dy): column -B^T C_JE C_EK (de_K/dp)_{x,y}.
// B = E3 gives the three rows of (10); the ground batch projects on tangent_basis().
// e_K is the unit vector of p_K (line_of_sight); both are passed so that the
// caller's e_K is the one differentiated.
template <int Rows>
struct KnownMarkerSensitivities {
  Eigen::Matrix<double, Rows, 3> tracker;
  Eigen::Matrix<double, Rows, 3> spacecraft;
  Eigen::Matrix<double, Rows, 3> marker;
  Eigen::Matrix<double, Rows, 1> focal_scale;
  Eigen::Matrix<double, Rows, 2> centroid;
};
// Instantiated for Rows = 2 (ground) and 3 (onboard).
template <int Rows>
Result<KnownMarkerSensitivities<Rows>> known_marker_sensitivities(const Eigen::Matrix<double, 3, Rows>& B,
                                                                  const Mat3& C_JE, const Mat3& C_EK,
                                                                  const Vec3& e_K, const Vec3& p_K,
                                                                  const Vec3& R_J, const Vec3& r_J);

// One line of sight for triangulation: projection centre R_J, unit direction
// e_J (from the ground point to R_J) and its theta Jacobian G (eq. 1).
struct LineOfSight {
  Vec3 R_J;
  Vec3 e_J;
  Mat3 G;
};

// Upper bound on the lines of sight in one triangulation (flight code is bounded;
// the ground tool intersects at most this many images of one object).
inline constexpr int kMaxLinesOfSight = 64;

// Eq. (2) generalised to n >= 2 lines: r* = (S^T S)^-1 S^T b with
// S = [Phi(e_1); ...; Phi(e_n)], b = [Phi(e_1) R_1; ...]. Rejects n < 2,
// n > kMaxLinesOfSight, non-finite input, zero directions and (near-)parallel
// lines (smallest eigenvalue of S^T S below kMinTriangulationEigenvalue).
inline constexpr double kMinTriangulationEigenvalue = 1e-8;
Result<Vec3> triangulate(const LineOfSight* lines, int n);

// Psi: r_J(true) = r*_J + Psi theta. The exact derivative of triangulate() with
// respect to theta, with S^T S = sum (E3 - e e^T):
//   Psi = -(S^T S)^-1 sum_k [ (e_k . d_k) G_k + e_k d_k^T G_k ],  d_k = R_k - r*.
// For intersecting lines d_k is parallel to e_k and this reduces to the form in
// method.md, -(S^T S)^-1 S^T [Phi(R_k - r*) G_k]; the second term is the
// correction for lines that miss each other.
Result<Mat3> triangulation_sensitivity(const LineOfSight* lines, int n, const Vec3& r_star);

// Eq. (4): two triangulations of the same marker from different image pairs,
//   z = r* - r**,  H = Psi_2 - Psi_1,  z = H theta.
struct TiePointRows {
  Vec3 z;
  Mat3 H;
};
Result<TiePointRows> tie_point_rows(const LineOfSight& a1, const LineOfSight& a2,
                                    const LineOfSight& b1, const LineOfSight& b2);

// Eq. (5): coplanarity of R_i - R_j, e_i, e_j, one scalar row
//   z = (R_i - R_j)^T [Phi(e_i) e_j],  h^T = (R_i - R_j)^T [Phi(e_j) G_i - Phi(e_i) G_j],
//   z = h^T theta.
struct ScalarRow {
  Vec3 h;
  double z;
};
Result<ScalarRow> coplanarity_row(const LineOfSight& i, const LineOfSight& j);

}  // namespace calib
