#pragma once
// The "fuzzy" observer of paper eq. (9). Each scalar measurement y = h^T x
// (+ noise of variance alpha) is turned into the equation h^T dx = z (8) with
// the innovation z = y - h^T x^(n), which is eq. (11) (and (6), (7)) with the
// x^(n) term moved to the left; then
//   K = P- h / (alpha + h^T P- h)
//   gamma_i = 1 + W_i z^2 / (beta + h^T P- h),   Gamma = diag(gamma)
//   P+ = Gamma (P- - K h^T P-) Gamma,   dx = K z,   x += dx.
// The paper has no prediction step (theta is constant): P- of the next step is
// P+. A theta that moves (docs/tracking.md) gets one between measurements,
// add_process_noise(): P <- P + diag(q) on theta, a random walk.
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
//
// Cost follows the states in use, not the capacity N: the states [0, used())
// are the only ones with a variance, a mean or a correlation; beyond them U
// is the identity, D and x are zero (the invariant every member keeps), so a
// measurement cannot move them and they cannot move it. The scalar update,
// the copy (operator=) and the projected covariance work on that prefix, and
// a block renewed past it joins it in O(M). A capacity of 58 with 28 states
// in use costs what a 28-state filter costs.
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
    used_ = N;
    while (used_ > 0 && D_(used_ - 1) == 0.0 && x_(used_ - 1) == 0.0) --used_;
    initialised_ = true;
    return Status::kOk;
  }

  // Starts with no state in use (every variance and mean zero); add_block()
  // then gives the states their priors. Unlike reset(), no N x N temporary.
  void clear() {
    release(0, used_);
    used_ = 0;
    initialised_ = true;
  }

  // Gives the states [i0, i0 + M), past those in use, the prior covariance P
  // (symmetric positive semidefinite, see ud_factorize), independent of the
  // others, mean zero. The same factor as reset() with P in that block.
  template <int M>
  Status add_block(int i0, const Eigen::Matrix<double, M, M>& P) {
    if (!initialised_) return Status::kNotInitialised;
    if (i0 < used_ || i0 + M > N) return Status::kBadParameter;
    Eigen::Matrix<double, M, M> U;
    Eigen::Matrix<double, M, 1> D;
    const Status s = ud_factorize<M>(P, U, D);
    if (s != Status::kOk) return s;
    U_.template block<M, M>(i0, i0) = U;
    D_.template segment<M>(i0) = D;
    used_ = i0 + M;
    return Status::kOk;
  }

  FuzzyObserverN() = default;
  FuzzyObserverN(const FuzzyObserverN&) = default;
  // Copies the states in use only: O(used^2), not O(N^2).
  FuzzyObserverN& operator=(const FuzzyObserverN& o) {
    if (this == &o) return *this;
    const int n = o.used_;
    if (used_ > n) release(n, used_);
    x_.head(n) = o.x_.head(n);
    D_.head(n) = o.D_.head(n);
    for (int j = 1; j < n; ++j) U_.col(j).head(j) = o.U_.col(j).head(j);
    used_ = n;
    initialised_ = o.initialised_;
    return *this;
  }

  // One step of eq. (9) for the measurement y of h^T x. On error the state is
  // left unchanged. nis, if given, receives z^2 / (alpha + h^T P- h): over
  // rows with independent noise processed in turn with W = 0, these terms add
  // up to the normalised innovation squared of the rows taken together
  // (the sequential form of z^T S^-1 z; docs/performance.md).
  Status update(const VecN& h, double y, const FuzzyObserverParams& params, double* nis = nullptr) {
    if (!initialised_) return Status::kNotInitialised;
    if (!h.allFinite() || !std::isfinite(y)) return Status::kNonFinite;
    const Status ps = params.validate();
    if (ps != Status::kOk) return ps;
    // The states past the prefix have no variance, no mean and no correlation:
    // whatever h says of them changes nothing (K is zero there, and they add
    // nothing to h^T x or h^T P h).
    const int n = used_;
    const double z = y - h.head(n).dot(x_.head(n));  // innovation, the z of eqs. (8), (9)

    // Bierman's scalar measurement update of U and D for variance alpha. D and
    // the running sums a_j depend only on f = U^T h and v = D f, so they are
    // computed and checked first; U is then updated in place (no N x N copy).
    VecN f;
    unit_upper_transpose_times(h, n, f);
    VecN v;
    VecN D;
    VecN a_before;  // a_{j-1}
    double a = params.alpha;
    for (int j = 0; j < n; ++j) {
      v(j) = D_(j) * f(j);
      a_before(j) = a;
      a += f(j) * v(j);
      D(j) = D_(j) * a_before(j) / a;
    }
    // a = alpha + h^T P- h.
    const double hPh = a - params.alpha;
    const Vec3 g = Vec3::Ones() + params.W * (z * z / (params.beta + hPh));
    if (!D.head(n).allFinite() || (D.head(n).array() < 0.0).any() || !std::isfinite(a) || !g.allFinite()) {
      return Status::kSingularGeometry;
    }
    if (nis != nullptr) *nis = z * z / a;
    if (n == 0) return Status::kOk;  // nothing in use: nothing to update
    VecN b;  // ends as P- h
    b(0) = v(0);
    for (int j = 1; j < n; ++j) {
      const double lambda = -f(j) / a_before(j);
      for (int i = 0; i < j; ++i) {
        const double u_old = U_(i, j);
        U_(i, j) = u_old + b(i) * lambda;
        b(i) += u_old * v(j);
      }
      b(j) = v(j);
    }
    D_.head(n) = D.head(n);

    // Inflation of eq. (9), theta only, applied to the factors: only the rows
    // and columns of theta change.
    if ((g.array() != 1.0).any()) {
      VecN gamma = VecN::Ones();
      gamma.template segment<3>(T0) = g;
      for (int j = 0; j < used_; ++j) {
        for (int i = 0; i < j; ++i) U_(i, j) *= gamma(i) / gamma(j);
      }
      D_.head(used_) = D_.head(used_).cwiseProduct(gamma.head(used_).cwiseProduct(gamma.head(used_)));
    }
    x_.head(n) += (b.head(n) / a) * z;  // K z, K = P- h / a
    return Status::kOk;
  }

  // Replaces the block [i0, i0 + M) by an independent state with mean zero and
  // covariance `prior` (diagonal): the old block is marginalised out. Used for
  // nuisances that are renewed (a new image's tracker error, a new marker).
  // O(N M) for a leading block (the trailing part of U D U^T depends only on
  // the trailing part of U and D) and for a block past the states in use (it
  // is uncorrelated with all of them); O(used^2 M) in the middle (marginalise).
  template <int M>
  Status renew_block(int i0, const Eigen::Matrix<double, M, 1>& prior_variance) {
    if (!initialised_) return Status::kNotInitialised;
    if (i0 < 0 || i0 + M > N) return Status::kBadParameter;
    if (!prior_variance.allFinite() || (prior_variance.array() < 0.0).any()) return Status::kBadParameter;
    const bool in_use = i0 < used_;
    if (used_ < i0 + M) used_ = i0 + M;  // the states joining the prefix are unused: identity, zero
    if (i0 == 0) {
      U_.template topRows<M>().leftCols(used_).setZero();
      U_.template topLeftCorner<M, M>().setIdentity();
    } else if (in_use) {
      marginalise(i0, i0 + M);
    }
    D_.template segment<M>(i0) = prior_variance;
    x_.template segment<M>(i0).setZero();
    return Status::kOk;
  }

  // Time update of a random walk on theta: P <- P + sum_i q_i e_i e_i^T over
  // the three theta axes (q_i = rate_i dt, rad^2), each a rank-one Agee-Turner
  // update of the factors (the same as marginalise() uses). The mean does not
  // move. Theta is inside the states in use, so the prefix is unchanged.
  Status add_process_noise(const Vec3& q) {
    if (!initialised_) return Status::kNotInitialised;
    if (!q.allFinite()) return Status::kNonFinite;
    if ((q.array() < 0.0).any()) return Status::kBadParameter;
    if (used_ < T0 + 3) return Status::kBadParameter;  // theta has no prior yet
    for (int i = 0; i < 3; ++i) {
      if (q(i) == 0.0) continue;
      VecN w = VecN::Zero();
      w(T0 + i) = 1.0;
      agee_turner(T0 + i + 1, q(i), w);  // w is zero past T0 + i: later columns are unchanged
    }
    return Status::kOk;
  }

  [[nodiscard]] const VecN& state() const { return x_; }
  [[nodiscard]] Vec3 theta() const { return x_.template segment<3>(T0); }
  void set_state(const VecN& x) {
    x_ = x;
    for (int j = N - 1; j >= used_; --j) {
      if (x(j) != 0.0) {
        used_ = j + 1;
        break;
      }
    }
  }
  [[nodiscard]] MatN covariance() const { return U_ * D_.asDiagonal() * U_.transpose(); }
  [[nodiscard]] Mat3 theta_covariance() const {
    // Rows T0..T0+2 of U D^1/2 over the states in use: no N x N product.
    // Runtime width, fixed capacity (MaxCols N): static storage, never the heap.
    const Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, N> L =
        U_.template middleRows<3>(T0).leftCols(used_) * D_.head(used_).cwiseSqrt().asDiagonal();
    return L * L.transpose();
  }
  // A P A^T as (A U) D (A U)^T over the states in use: O(R used^2), no N x N product.
  template <int R>
  [[nodiscard]] Eigen::Matrix<double, R, R> projected_covariance(const Eigen::Matrix<double, R, N>& A) const {
    const int n = used_;
    Eigen::Matrix<double, N, R> G;  // (A U)^T, rows [0, n)
    for (int r = 0; r < R; ++r) {
      const VecN a = A.row(r).transpose();
      VecN g;
      unit_upper_transpose_times(a, n, g);
      G.col(r).head(n) = g.head(n);
    }
    Eigen::Matrix<double, R, R> S;
    for (int r = 0; r < R; ++r) {
      for (int c = 0; c <= r; ++c) {
        S(r, c) = S(c, r) = G.col(r).head(n).cwiseProduct(G.col(c).head(n)).dot(D_.head(n));
      }
    }
    return S;
  }
  [[nodiscard]] const MatN& U() const { return U_; }
  [[nodiscard]] const VecN& D() const { return D_; }
  [[nodiscard]] int used() const { return used_; }  // states [0, used) take part
  [[nodiscard]] bool initialised() const { return initialised_; }

  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.x_, s.U_, s.D_, s.used_, s.initialised_);
  }

 private:
  // f = U^T h on the states [0, n): U is unit upper triangular.
  void unit_upper_transpose_times(const VecN& h, int n, VecN& f) const {
    for (int j = 0; j < n; ++j) f(j) = h(j) + U_.col(j).head(j).dot(h.head(j));
  }

  // States [from, to) back to unused: identity columns of U, zero D and x.
  void release(int from, int to) {
    for (int j = from; j < to; ++j) {
      U_.col(j).head(j).setZero();
      D_(j) = 0.0;
      x_(j) = 0.0;
    }
  }

  // Removes the block [b0, b1) (0 < b0 < b1 <= used) from P without touching
  // the marginal of the other states, leaving the block's states with zero
  // variance. P = sum_j d_j u_j u_j^T over the columns u_j of U. The columns
  // after the block lose their block rows (those carry only the block's
  // correlations); the block's own columns are dropped, but their part above
  // the block, d_j w_j w_j^T, is part of the leading states' covariance and is
  // folded into the leading factor by rank-one updates (Agee-Turner), which
  // leave every other entry of U and D as they are.
  void marginalise(int b0, int b1) {
    U_.block(b0, b1, b1 - b0, used_ - b1).setZero();
    for (int j = b0; j < b1; ++j) {
      VecN w;
      w.head(b0) = U_.col(j).head(b0);
      agee_turner(b0, D_(j), w);
    }
    release(b0, b1);
  }

  // U D U^T + c w w^T on the leading m states, w supported there (Bierman 1977, Agee-Turner).
  void agee_turner(int m, double c, VecN& w) {
    for (int j = m - 1; j >= 0 && c > 0.0; --j) {
      const double s = w(j);
      if (s == 0.0) continue;  // column j unchanged, w above unchanged
      const double d = D_(j) + c * s * s;
      const double beta = c * s / d;
      c = c * D_(j) / d;
      D_(j) = d;
      for (int i = 0; i < j; ++i) {
        w(i) -= s * U_(i, j);
        U_(i, j) += beta * w(i);
      }
    }
  }

  VecN x_{VecN::Zero()};
  MatN U_{MatN::Identity()};
  VecN D_{VecN::Ones()};
  int used_{N};
  bool initialised_{false};
};

// The paper's observer: theta alone.
using FuzzyObserver = FuzzyObserverN<3>;

}  // namespace calib
