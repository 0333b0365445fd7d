#pragma once
// The "fuzzy" observer of paper eq. (9). Each scalar measurement y = h^T x
// (+ noise of variance alpha) is turned into the equation h^T dx = z (8) with
// the innovation z = y - h^T x^(n), which is eq. (11) (and (6), (7)) with the
// x^(n) term moved to the left; then
//   K = P- h / (alpha + h^T P- h)
//   gamma_i = 1 + W_i z^2 / (beta + h^T P- h),   Gamma = diag(gamma)
//   P+ = Gamma (P- - K h^T P-) Gamma,   dx = K z,   x += dx.
// There is no prediction step (theta is constant): P- of the next step is P+.
// With W = 0 it is recursive least squares with measurement variance alpha.
//
// The state is theta (three components from index T0) and, optionally,
// nuisance parameters that the onboard filter carries (OnboardCalibrator); the
// paper's W acts on theta only, nuisances are never inflated.
//
// P is held in U-D form, P = U D U^T with U unit upper triangular and D
// diagonal, and updated with Bierman's scalar algorithm. Gamma P Gamma is applied
// to the factors exactly: U <- Gamma U Gamma^-1 (still unit upper triangular),
// D <- Gamma^2 D. A state with exactly zero variance (a nuisance switched off)
// is allowed: its D entry stays zero and it takes no part in the updates.
#include <cmath>

#include "calib/core/status.hpp"
#include "calib/core/types.hpp"

namespace calib {

struct FuzzyObserverParams {
  double alpha{1.0};          // measurement variance of the scalar equation
  double beta{1.0};           // normaliser of the inflation
  Vec3 W{Vec3::Zero()};       // inflation weights of theta, W_i >= 0
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.alpha, s.beta, s.W);
  }

  [[nodiscard]] Status validate() const {
    if (!std::isfinite(alpha) || !std::isfinite(beta) || !W.allFinite()) return Status::kNonFinite;
    if (!(alpha > 0.0) || !(beta > 0.0) || (W.array() < 0.0).any()) return Status::kBadParameter;
    return Status::kOk;
  }
};

// U-D factorisation P = U D U^T of a symmetric positive-(semi)definite matrix.
// A zero diagonal entry is accepted only with a zero row and column. Fails with
// kBadParameter otherwise (P not symmetric, not positive semidefinite).
template <int N>
Status ud_factorize(const Eigen::Matrix<double, N, N>& P, Eigen::Matrix<double, N, N>& U,
                    Eigen::Matrix<double, N, 1>& D) {
  using MatN = Eigen::Matrix<double, N, N>;
  if (!P.allFinite()) return Status::kNonFinite;
  const double scale = P.cwiseAbs().maxCoeff();
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale) return Status::kBadParameter;
  // Upper-triangular factorisation from the last column backwards (Bierman 1977).
  MatN Pw = 0.5 * (P + P.transpose());
  MatN Uo = MatN::Identity();
  Eigen::Matrix<double, N, 1> Do = Eigen::Matrix<double, N, 1>::Zero();
  for (int j = N - 1; j >= 0; --j) {
    const double d = Pw(j, j);
    if (d == 0.0) {
      for (int i = 0; i < j; ++i) {
        if (std::abs(Pw(i, j)) > 1e-12 * scale) return Status::kBadParameter;
      }
      continue;  // a switched-off state: zero column of U above the diagonal
    }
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

template <int N, int T0 = 0>
class FuzzyObserverN {
 public:
  static_assert(T0 >= 0 && T0 + 3 <= N, "theta is three consecutive states");
  using VecN = Eigen::Matrix<double, N, 1>;
  using MatN = Eigen::Matrix<double, N, N>;

  // P0 must be symmetric positive (semi)definite (see ud_factorize); x0 finite.
  Status reset(const VecN& x0, const MatN& P0) {
    if (!x0.allFinite()) return Status::kNonFinite;
    MatN U;
    VecN D;
    const Status s = ud_factorize<N>(P0, U, D);
    if (s != Status::kOk) return s;
    x_ = x0;
    U_ = U;
    D_ = D;
    initialised_ = true;
    return Status::kOk;
  }

  // One step of eq. (9) for the measurement y of h^T x. On error the state is
  // left unchanged.
  Status update(const VecN& h, double y, const FuzzyObserverParams& params) {
    if (!initialised_) return Status::kNotInitialised;
    if (!h.allFinite() || !std::isfinite(y)) return Status::kNonFinite;
    const Status ps = params.validate();
    if (ps != Status::kOk) return ps;
    const double z = y - h.dot(x_);  // innovation, the z of eqs. (8), (9)

    // Bierman's scalar measurement update of U and D for variance alpha. D and
    // the running sums a_j depend only on f = U^T h and v = D f, so they are
    // computed and checked first; U is then updated in place (no N x N copy).
    const VecN f = U_.transpose() * h;
    const VecN v = D_.cwiseProduct(f);
    VecN D;
    VecN a_before;  // a_{j-1}
    double a = params.alpha;
    for (int j = 0; j < N; ++j) {
      a_before(j) = a;
      a += f(j) * v(j);
      D(j) = D_(j) * a_before(j) / a;
    }
    // a = alpha + h^T P- h.
    const double hPh = a - params.alpha;
    const Vec3 g = Vec3::Ones() + params.W * (z * z / (params.beta + hPh));
    if (!D.allFinite() || (D.array() < 0.0).any() || !std::isfinite(a) || !g.allFinite()) {
      return Status::kSingularGeometry;
    }
    VecN b;  // ends as P- h
    b(0) = v(0);
    for (int j = 1; j < N; ++j) {
      const double lambda = -f(j) / a_before(j);
      for (int i = 0; i < j; ++i) {
        const double u_old = U_(i, j);
        U_(i, j) = u_old + b(i) * lambda;
        b(i) += u_old * v(j);
      }
      b(j) = v(j);
    }
    const VecN K = b / a;
    D_ = D;

    // Inflation of eq. (9), theta only, applied to the factors: only the rows
    // and columns of theta change.
    if ((g.array() != 1.0).any()) {
      VecN gamma = VecN::Ones();
      gamma.template segment<3>(T0) = g;
      for (int j = 0; j < N; ++j) {
        for (int i = 0; i < j; ++i) U_(i, j) *= gamma(i) / gamma(j);
      }
      D_ = D_.cwiseProduct(gamma.cwiseProduct(gamma));
    }
    x_ += K * z;
    return Status::kOk;
  }

  // Replaces the block [i0, i0 + M) by an independent state with mean zero and
  // covariance `prior` (diagonal): the old block is marginalised out. Used for
  // nuisances that are renewed (a new image's tracker error, a new marker).
  // A leading block (i0 == 0) costs O(N M): the trailing part of U D U^T
  // depends only on the trailing part of U and D, so the factors are edited in
  // place. Elsewhere P is rebuilt and refactorised, O(N^3).
  template <int M>
  Status renew_block(int i0, const Eigen::Matrix<double, M, 1>& prior_variance) {
    if (!initialised_) return Status::kNotInitialised;
    if (i0 < 0 || i0 + M > N) return Status::kBadParameter;
    if (!prior_variance.allFinite() || (prior_variance.array() < 0.0).any()) return Status::kBadParameter;
    if (i0 == 0) {
      U_.template topRows<M>().setZero();
      U_.template topLeftCorner<M, M>().setIdentity();
      D_.template head<M>() = prior_variance;
      x_.template head<M>().setZero();
      return Status::kOk;
    }
    MatN P = covariance();
    P.template middleRows<M>(i0).setZero();
    P.template middleCols<M>(i0).setZero();
    P.template block<M, M>(i0, i0) = prior_variance.asDiagonal();
    MatN U;
    VecN D;
    const Status s = ud_factorize<N>(P, U, D);
    if (s != Status::kOk) return s;
    U_ = U;
    D_ = D;
    x_.template segment<M>(i0).setZero();
    return Status::kOk;
  }

  [[nodiscard]] const VecN& state() const { return x_; }
  [[nodiscard]] Vec3 theta() const { return x_.template segment<3>(T0); }
  void set_state(const VecN& x) { x_ = x; }
  [[nodiscard]] MatN covariance() const { return U_ * D_.asDiagonal() * U_.transpose(); }
  [[nodiscard]] Mat3 theta_covariance() const {
    // Rows T0..T0+2 of U D^1/2: no full N x N product.
    const Eigen::Matrix<double, 3, N> L = U_.template middleRows<3>(T0) * D_.cwiseSqrt().asDiagonal();
    return L * L.transpose();
  }
  [[nodiscard]] const MatN& U() const { return U_; }
  [[nodiscard]] const VecN& D() const { return D_; }
  [[nodiscard]] bool initialised() const { return initialised_; }

  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.x_, s.U_, s.D_, s.initialised_);
  }

 private:
  VecN x_{VecN::Zero()};
  MatN U_{MatN::Identity()};
  VecN D_{VecN::Ones()};
  bool initialised_{false};
};

// The paper's observer: theta alone.
using FuzzyObserver = FuzzyObserverN<3>;

}  // namespace calib
