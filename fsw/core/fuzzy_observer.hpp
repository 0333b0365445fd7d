#pragma once
// The "fuzzy" observer of paper eq. (9). Each scalar measurement y = h^T theta
// (+ noise) is turned into the equation h^T dtheta = z (8) with the innovation
// z = y - h^T theta^(n), which is eq. (11) (and (6), (7)) with the theta^(n)
// term moved to the left; then
//   K = P- h / (alpha + h^T P- h)
//   gamma_i = 1 + W_i z^2 / (beta + h^T P- h),   Gamma = diag(gamma)
//   P+ = Gamma (P- - K h^T P-) Gamma,   dtheta = K z,   theta += dtheta.
// There is no prediction step (theta is constant): P- of the next step is P+.
// With W = 0 it is recursive least squares with measurement variance alpha.
//
// P is held in U-D form, P = U D U^T with U unit upper triangular and D
// diagonal, and updated with Bierman's scalar algorithm. Gamma P Gamma is applied
// to the factors exactly: U <- Gamma U Gamma^-1 (still unit upper triangular),
// D <- Gamma^2 D.
#include "core/status.hpp"
#include "core/types.hpp"

namespace calib {

struct FuzzyObserverParams {
  double alpha{1.0};          // measurement variance of the scalar equation
  double beta{1.0};           // normaliser of the inflation
  Vec3 W{Vec3::Zero()};       // inflation weights, W_i >= 0

  [[nodiscard]] Status validate() const;
};

class FuzzyObserver {
 public:
  // P0 must be symmetric positive definite; theta0 finite.
  Status reset(const Vec3& theta0, const Mat3& P0);

  // One step of eq. (9) for the measurement y of h^T theta. On error the state is
  // left unchanged.
  Status update(const Vec3& h, double y, const FuzzyObserverParams& params);

  [[nodiscard]] const Vec3& theta() const { return theta_; }
  void set_theta(const Vec3& theta) { theta_ = theta; }
  [[nodiscard]] Mat3 covariance() const;
  [[nodiscard]] const Mat3& U() const { return U_; }
  [[nodiscard]] const Vec3& D() const { return D_; }
  [[nodiscard]] bool initialised() const { return initialised_; }

 private:
  Vec3 theta_{Vec3::Zero()};
  Mat3 U_{Mat3::Identity()};
  Vec3 D_{Vec3::Ones()};
  bool initialised_{false};
};

// U-D factorisation P = U D U^T of a symmetric positive-definite 3x3 matrix.
// Fails with kBadParameter if P is not SPD.
Status ud_factorize(const Mat3& P, Mat3& U, Vec3& D);

}  // namespace calib
