#include "core/fuzzy_observer.hpp"

#include <cmath>

namespace calib {

Status FuzzyObserverParams::validate() const {
  if (!std::isfinite(alpha) || !std::isfinite(beta) || !W.allFinite()) return Status::kNonFinite;
  if (!(alpha > 0.0) || !(beta > 0.0) || (W.array() < 0.0).any()) return Status::kBadParameter;
  return Status::kOk;
}

Status ud_factorize(const Mat3& P, Mat3& U, Vec3& D) {
  if (!P.allFinite()) return Status::kNonFinite;
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > 1e-12 * P.cwiseAbs().maxCoeff()) {
    return Status::kBadParameter;
  }
  // Upper-triangular factorisation from the last column backwards (Bierman 1977).
  Mat3 Pw = 0.5 * (P + P.transpose());
  Mat3 Uo = Mat3::Identity();
  Vec3 Do = Vec3::Zero();
  for (int j = 2; j >= 0; --j) {
    const double d = Pw(j, j);
    if (!(d > 0.0)) return Status::kBadParameter;
    Do(j) = d;
    for (int i = 0; i < j; ++i) Uo(i, j) = Pw(i, j) / d;
    for (int k = 0; k < j; ++k) {
      for (int i = 0; i <= k; ++i) Pw(i, k) -= Uo(i, j) * Uo(k, j) * d;
    }
  }
  U = Uo;
  D = Do;
  return Status::kOk;
}

Status FuzzyObserver::reset(const Vec3& theta0, const Mat3& P0) {
  if (!theta0.allFinite()) return Status::kNonFinite;
  Mat3 U;
  Vec3 D;
  const Status s = ud_factorize(P0, U, D);
  if (s != Status::kOk) return s;
  theta_ = theta0;
  U_ = U;
  D_ = D;
  initialised_ = true;
  return Status::kOk;
}

Mat3 FuzzyObserver::covariance() const { return U_ * D_.asDiagonal() * U_.transpose(); }

Status FuzzyObserver::update(const Vec3& h, double y, const FuzzyObserverParams& params) {
  if (!initialised_) return Status::kNotInitialised;
  if (!h.allFinite() || !std::isfinite(y)) return Status::kNonFinite;
  const Status ps = params.validate();
  if (ps != Status::kOk) return ps;
  const double z = y - h.dot(theta_);  // innovation, the z of eqs. (8), (9)

  // Bierman's scalar measurement update of U and D for variance alpha.
  const Vec3 f = U_.transpose() * h;
  const Vec3 v = D_.cwiseProduct(f);
  Mat3 U = U_;
  Vec3 D;
  Vec3 b;
  double a = params.alpha + f(0) * v(0);
  D(0) = D_(0) * params.alpha / a;
  b(0) = v(0);
  for (int j = 1; j < 3; ++j) {
    const double a_prev = a;
    a += f(j) * v(j);
    const double lambda = -f(j) / a_prev;
    D(j) = D_(j) * a_prev / a;
    for (int i = 0; i < j; ++i) {
      const double u_old = U(i, j);
      U(i, j) = u_old + b(i) * lambda;
      b(i) += u_old * v(j);
    }
    b(j) = v(j);
  }
  // a = alpha + h^T P- h; b = P- h.
  const double hPh = a - params.alpha;
  const Vec3 K = b / a;

  // Inflation of eq. (9) applied to the factors.
  const Vec3 gamma = Vec3::Ones() + params.W * (z * z / (params.beta + hPh));
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < j; ++i) U(i, j) *= gamma(i) / gamma(j);
  }
  D = D.cwiseProduct(gamma.cwiseProduct(gamma));
  if (!D.allFinite() || !(D.minCoeff() > 0.0) || !U.allFinite()) return Status::kSingularGeometry;

  theta_ += K * z;
  U_ = U;
  D_ = D;
  return Status::kOk;
}

}  // namespace calib
