#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "calib/core/fuzzy_observer.hpp"
#include "calib/core/measurement.hpp"
#include "calib/sim/random.hpp"

using namespace calib;

namespace {

// Eq. (9) written literally in covariance form: the reference for the U-D code.
struct DenseFuzzyObserver {
  Vec3 theta;
  Mat3 P;
  void update(const Vec3& h, double y, const FuzzyObserverParams& p) {
    const double z = y - h.dot(theta);
    const double hPh = h.dot(P * h);
    const Vec3 K = P * h / (p.alpha + hPh);
    const Vec3 gamma = Vec3::Ones() + p.W * (z * z / (p.beta + hPh));
    const Mat3 G = gamma.asDiagonal();
    P = G * (P - K * h.transpose() * P) * G.transpose();
    theta += K * z;
  }
};

struct Row {
  Vec3 h;
  double z;
};

std::vector<Row> random_rows(sim::Rng& rng, int n, const Vec3& truth, double noise) {
  std::vector<Row> rows;
  for (int i = 0; i < n; ++i) {
    const Vec3 h(rng.normal(), rng.normal(), 0.1 * rng.normal());  // weak third axis, as theta3
    rows.push_back({h, h.dot(truth) + noise * rng.normal()});
  }
  return rows;
}

Mat3 random_spd(sim::Rng& rng, double scale) {
  Mat3 A;
  for (int k = 0; k < 9; ++k) A.data()[k] = rng.normal();
  return scale * (A * A.transpose() + 0.1 * Mat3::Identity());
}

}  // namespace

TEST(FuzzyObserver, UdFactorisationReproducesMatrix) {
  sim::Rng rng(10);
  for (int i = 0; i < 100; ++i) {
    const Mat3 P = random_spd(rng, std::pow(10.0, rng.uniform(-12, 3)));
    Mat3 U;
    Vec3 D;
    ASSERT_EQ(ud_factorize(P, U, D), Status::kOk);
    EXPECT_EQ(U.diagonal(), Vec3::Ones());
    EXPECT_EQ(U(1, 0), 0.0);
    EXPECT_EQ(U(2, 0), 0.0);
    EXPECT_EQ(U(2, 1), 0.0);
    EXPECT_LT(((U * D.asDiagonal() * U.transpose()) - P).cwiseAbs().maxCoeff(), 1e-13 * P.cwiseAbs().maxCoeff());
  }
}

TEST(FuzzyObserver, WithZeroWEqualsBatchLeastSquares) {
  sim::Rng rng(11);
  const Vec3 truth(1e-3, -2e-3, 5e-3);
  const auto rows = random_rows(rng, 60, truth, 1e-5);
  const FuzzyObserverParams p{1e-10, 1.0, Vec3::Zero()};
  // With an informative prior: batch = (P0^-1 + sum h h^T / a)^-1 (P0^-1 theta0 + sum h z / a).
  const Vec3 theta0(1e-4, 2e-4, -3e-4);
  const Mat3 P0 = Vec3(1e-6, 2e-6, 4e-6).asDiagonal();
  Mat3 N = P0.inverse();
  Vec3 b = P0.inverse() * theta0;
  for (const auto& r : rows) {
    N += r.h * r.h.transpose() / p.alpha;
    b += r.h * r.z / p.alpha;
  }
  const Vec3 batch = N.ldlt().solve(b);
  FuzzyObserver obs;
  ASSERT_EQ(obs.reset(theta0, P0), Status::kOk);
  for (const auto& r : rows) ASSERT_EQ(obs.update(r.h, r.z, p), Status::kOk);
  EXPECT_LT((obs.theta() - batch).norm() / batch.norm(), 1e-9);
  EXPECT_LT((obs.covariance() - N.inverse()).cwiseAbs().maxCoeff() / N.inverse().cwiseAbs().maxCoeff(), 1e-9);

  // With a diffuse prior: plain least squares of the same rows.
  Eigen::MatrixXd H(rows.size(), 3);
  Eigen::VectorXd z(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    H.row(static_cast<Eigen::Index>(i)) = rows[i].h.transpose();
    z(static_cast<Eigen::Index>(i)) = rows[i].z;
  }
  const Vec3 lsq = H.colPivHouseholderQr().solve(z);
  FuzzyObserver diffuse;
  ASSERT_EQ(diffuse.reset(Vec3::Zero(), Mat3::Identity() * 1e4), Status::kOk);
  for (const auto& r : rows) ASSERT_EQ(diffuse.update(r.h, r.z, p), Status::kOk);
  EXPECT_LT((diffuse.theta() - lsq).norm() / lsq.norm(), 1e-9);
}

TEST(FuzzyObserver, UdFormEqualsCovarianceFormWithInflation) {
  sim::Rng rng(12);
  const Vec3 truth(3e-3, -1e-3, 4e-3);
  const auto rows = random_rows(rng, 200, truth, 1e-4);
  FuzzyObserver ud;
  const Mat3 P0 = random_spd(rng, 1e-5);
  ASSERT_EQ(ud.reset(Vec3::Zero(), P0), Status::kOk);
  DenseFuzzyObserver dense{Vec3::Zero(), P0};
  const FuzzyObserverParams p{1e-8, 1e-9, Vec3(1e-3, 1e-3, 4e-3)};
  for (const auto& r : rows) {
    ASSERT_EQ(ud.update(r.h, r.z, p), Status::kOk);
    dense.update(r.h, r.z, p);
    ASSERT_LT((ud.theta() - dense.theta).norm(), 1e-9 * dense.theta.norm() + 1e-15);
    ASSERT_LT((ud.covariance() - dense.P).cwiseAbs().maxCoeff(), 1e-9 * dense.P.cwiseAbs().maxCoeff());
  }
  // The inflation is active: P is larger than without it.
  FuzzyObserver rls;
  ASSERT_EQ(rls.reset(Vec3::Zero(), P0), Status::kOk);
  for (const auto& r : rows) ASSERT_EQ(rls.update(r.h, r.z, FuzzyObserverParams{p.alpha, p.beta, Vec3::Zero()}), Status::kOk);
  EXPECT_GT(ud.covariance().trace(), 1.01 * rls.covariance().trace());
}

TEST(FuzzyObserver, CovarianceStaysSymmetricPositiveDefiniteOver1e5Updates) {
  sim::Rng rng(13);
  FuzzyObserver obs;
  ASSERT_EQ(obs.reset(Vec3::Zero(), Mat3::Identity() * 1e-4), Status::kOk);
  double min_eig = 1e300;
  for (int i = 0; i < 100000; ++i) {
    const Vec3 h(rng.normal(), rng.normal(), rng.normal() * std::pow(10.0, rng.uniform(-4, 1)));
    const double alpha = std::pow(10.0, rng.uniform(-12, -6));
    const FuzzyObserverParams p{alpha, std::pow(10.0, rng.uniform(-10, -4)),
                                Vec3(rng.uniform(0, 1e-3), rng.uniform(0, 1e-3), rng.uniform(0, 4e-3))};
    const double z = std::sqrt(alpha) * rng.normal() * 3.0;
    ASSERT_EQ(obs.update(h, z, p), Status::kOk) << i;
    ASSERT_GT(obs.D().minCoeff(), 0.0) << i;
    if (i % 1000 == 0) {
      const Mat3 P = obs.covariance();
      ASSERT_LT((P - P.transpose()).cwiseAbs().maxCoeff(), 1e-15 * P.cwiseAbs().maxCoeff()) << i;
      const Eigen::SelfAdjointEigenSolver<Mat3> eig(P);
      min_eig = std::min(min_eig, eig.eigenvalues()(0) / eig.eigenvalues()(2));
      ASSERT_GT(eig.eigenvalues()(0), 0.0) << i;
    }
  }
  EXPECT_GT(min_eig, 0.0);
}

TEST(FuzzyObserver, RejectsBadInputAndLeavesStateUnchanged) {
  FuzzyObserver obs;
  const FuzzyObserverParams ok{1e-8, 1.0, Vec3::Zero()};
  EXPECT_EQ(obs.update(Vec3(1, 0, 0), 1.0, ok), Status::kNotInitialised);
  Mat3 not_spd = Mat3::Identity();
  not_spd(2, 2) = -1.0;
  EXPECT_EQ(obs.reset(Vec3::Zero(), not_spd), Status::kBadParameter);
  Mat3 asym = Mat3::Identity();
  asym(0, 1) = 0.5;
  EXPECT_EQ(obs.reset(Vec3::Zero(), asym), Status::kBadParameter);
  EXPECT_EQ(obs.reset(Vec3(std::nan(""), 0, 0), Mat3::Identity()), Status::kNonFinite);
  ASSERT_EQ(obs.reset(Vec3(1, 2, 3), Mat3::Identity()), Status::kOk);
  const Vec3 th = obs.theta();
  const Mat3 P = obs.covariance();
  EXPECT_EQ(obs.update(Vec3(std::nan(""), 0, 0), 1.0, ok), Status::kNonFinite);
  EXPECT_EQ(obs.update(Vec3(1, 0, 0), INFINITY, ok), Status::kNonFinite);
  EXPECT_EQ(obs.update(Vec3(1, 0, 0), 1.0, FuzzyObserverParams{0.0, 1.0, Vec3::Zero()}), Status::kBadParameter);
  EXPECT_EQ(obs.update(Vec3(1, 0, 0), 1.0, FuzzyObserverParams{1.0, -1.0, Vec3::Zero()}), Status::kBadParameter);
  EXPECT_EQ(obs.update(Vec3(1, 0, 0), 1.0, FuzzyObserverParams{1.0, 1.0, Vec3(0, -1, 0)}), Status::kBadParameter);
  EXPECT_EQ(obs.theta(), th);
  EXPECT_EQ(obs.covariance(), P);
}

TEST(FuzzyObserver, RenewBlockMarginalisesAndResets) {
  sim::Rng rng(14);
  using Obs = FuzzyObserverN<6>;
  Obs obs;
  Eigen::Matrix<double, 6, 6> A;
  for (int k = 0; k < 36; ++k) A.data()[k] = rng.normal();
  const Eigen::Matrix<double, 6, 6> P0 = A * A.transpose() + Eigen::Matrix<double, 6, 6>::Identity();
  Eigen::Matrix<double, 6, 1> x0;
  x0 << 1, 2, 3, 4, 5, 6;
  ASSERT_EQ(obs.reset(x0, P0), Status::kOk);
  ASSERT_EQ(obs.renew_block<3>(3, Vec3(0.5, 0.0, 2.0)), Status::kOk);
  const auto P = obs.covariance();
  // theta's block and mean untouched, cross terms gone, the new prior in place.
  const Mat3 dtheta = P.topLeftCorner<3, 3>() - P0.topLeftCorner<3, 3>();
  EXPECT_LT(dtheta.cwiseAbs().maxCoeff(), 1e-12);
  const Mat3 cross = P.topRightCorner<3, 3>();
  EXPECT_LT(cross.cwiseAbs().maxCoeff(), 1e-12);
  const Mat3 fresh = P.bottomRightCorner<3, 3>() - Mat3(Vec3(0.5, 0.0, 2.0).asDiagonal());
  EXPECT_LT(fresh.cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(obs.theta(), Vec3(1, 2, 3));
  EXPECT_EQ(obs.state().tail<3>(), Vec3::Zero());
  EXPECT_EQ(obs.renew_block<3>(4, Vec3::Ones()), Status::kBadParameter);
  EXPECT_EQ(obs.renew_block<3>(3, Vec3(-1, 1, 1)), Status::kBadParameter);
}

TEST(FuzzyObserver, ZeroVarianceStatesTakeNoPart) {
  // A 6-state observer whose last three states have zero variance equals the
  // 3-state observer on the same rows, whatever those states' coefficients are.
  sim::Rng rng(15);
  FuzzyObserverN<6> big;
  FuzzyObserver small;
  const Mat3 P0 = random_spd(rng, 1e-4);
  Eigen::Matrix<double, 6, 6> P6 = Eigen::Matrix<double, 6, 6>::Zero();
  P6.topLeftCorner<3, 3>() = P0;
  ASSERT_EQ(big.reset(Eigen::Matrix<double, 6, 1>::Zero(), P6), Status::kOk);
  ASSERT_EQ(small.reset(Vec3::Zero(), P0), Status::kOk);
  const FuzzyObserverParams p{1e-8, 1e-9, Vec3(1e-3, 1e-3, 4e-3)};
  for (const auto& r : random_rows(rng, 100, Vec3(1e-3, 2e-3, -1e-3), 1e-4)) {
    Eigen::Matrix<double, 6, 1> h;
    h << r.h, rng.normal(), rng.normal(), rng.normal();
    ASSERT_EQ(big.update(h, r.z, p), Status::kOk);
    ASSERT_EQ(small.update(r.h, r.z, p), Status::kOk);
  }
  EXPECT_LT((big.theta() - small.theta()).norm(), 1e-12 * small.theta().norm());
  EXPECT_LT((big.theta_covariance() - small.covariance()).cwiseAbs().maxCoeff(),
            1e-10 * small.covariance().cwiseAbs().maxCoeff());
  const Mat3 off = big.covariance().bottomRightCorner<3, 3>();
  EXPECT_EQ(off, Mat3::Zero());
}

TEST(FuzzyObserver, LeadingBlockRenewalEqualsTheGeneralFormula) {
  // theta at index 3, a 3-state nuisance block in front renewed in O(N).
  sim::Rng rng(16);
  FuzzyObserverN<6, 3> obs;
  Eigen::Matrix<double, 6, 6> A;
  for (int k = 0; k < 36; ++k) A.data()[k] = rng.normal();
  const Eigen::Matrix<double, 6, 6> P0 = A * A.transpose() + Eigen::Matrix<double, 6, 6>::Identity();
  Eigen::Matrix<double, 6, 1> x0;
  x0 << 1, 2, 3, 4, 5, 6;
  ASSERT_EQ(obs.reset(x0, P0), Status::kOk);
  for (int i = 0; i < 5; ++i) {
    Eigen::Matrix<double, 6, 1> h;
    for (int k = 0; k < 6; ++k) h(k) = rng.normal();
    ASSERT_EQ(obs.update(h, rng.normal(), FuzzyObserverParams{0.1, 1.0, Vec3(0.01, 0.01, 0.01)}), Status::kOk);
  }
  const Eigen::Matrix<double, 6, 6> before = obs.covariance();
  const Eigen::Matrix<double, 6, 1> x_before = obs.state();
  const Vec3 theta = obs.theta();
  EXPECT_EQ(theta, obs.state().tail<3>());
  ASSERT_EQ(obs.renew_block<3>(0, Vec3(0.5, 0.0, 2.0)), Status::kOk);
  Eigen::Matrix<double, 6, 6> expect = Eigen::Matrix<double, 6, 6>::Zero();
  expect.topLeftCorner<3, 3>() = Vec3(0.5, 0.0, 2.0).asDiagonal();
  expect.bottomRightCorner<3, 3>() = before.bottomRightCorner<3, 3>();
  const Eigen::Matrix<double, 6, 6> diff = obs.covariance() - expect;
  EXPECT_LT(diff.cwiseAbs().maxCoeff(), 1e-12 * expect.cwiseAbs().maxCoeff());
  EXPECT_EQ(obs.theta(), theta);
  // The renewed block is a fresh state: mean zero (x0 and five updates left it non-zero).
  ASSERT_NE(Vec3(x_before.head<3>()), Vec3::Zero());
  EXPECT_EQ(Vec3(obs.state().head<3>()), Vec3::Zero());
  const Mat3 dth = obs.theta_covariance() - Mat3(before.bottomRightCorner<3, 3>());
  EXPECT_LT(dth.cwiseAbs().maxCoeff(), 1e-12);
}

namespace {

template <int N>
Eigen::Matrix<double, N, N> random_spd_n(sim::Rng& rng) {
  Eigen::Matrix<double, N, N> A;
  for (int k = 0; k < N * N; ++k) A.data()[k] = rng.normal();
  return A * A.transpose() + Eigen::Matrix<double, N, N>::Identity();
}

template <int N>
Eigen::Matrix<double, N, 1> random_vector(sim::Rng& rng) {
  Eigen::Matrix<double, N, 1> v;
  for (int k = 0; k < N; ++k) v(k) = rng.normal();
  return v;
}

template <int N, int T0>
double max_rel(const FuzzyObserverN<N, T0>& o, const Eigen::Matrix<double, N, N>& P) {
  return (o.covariance() - P).cwiseAbs().maxCoeff() / P.cwiseAbs().maxCoeff();
}

}  // namespace

TEST(FuzzyObserver, MiddleBlockRenewalEqualsTheGeneralFormula) {
  // A block in the middle of the states in use: marginalised by rank-one
  // updates of the leading factor, against the covariance edited and refactorised.
  sim::Rng rng(17);
  constexpr int N = 12;
  FuzzyObserverN<N, 0> obs;
  ASSERT_EQ(obs.reset(random_vector<N>(rng), random_spd_n<N>(rng)), Status::kOk);
  for (int i = 0; i < 8; ++i) {
    ASSERT_EQ(obs.update(random_vector<N>(rng), rng.normal(), FuzzyObserverParams{0.1, 1.0, Vec3::Zero()}), Status::kOk);
  }
  const Eigen::Matrix<double, N, N> before = obs.covariance();
  const Eigen::Matrix<double, N, 1> x_before = obs.state();
  ASSERT_EQ(obs.used(), N);
  ASSERT_EQ(obs.renew_block<3>(5, Vec3(0.5, 0.0, 2.0)), Status::kOk);
  Eigen::Matrix<double, N, N> expect = before;
  expect.middleRows<3>(5).setZero();
  expect.middleCols<3>(5).setZero();
  expect.block<3, 3>(5, 5) = Vec3(0.5, 0.0, 2.0).asDiagonal();
  EXPECT_LT(max_rel(obs, expect), 1e-13);
  Eigen::Matrix<double, N, 1> x_expect = x_before;
  x_expect.segment<3>(5).setZero();
  EXPECT_EQ(obs.state(), x_expect);
  // Still a U-D factor: unit upper triangular U, D >= 0.
  EXPECT_EQ(obs.U().diagonal(), (Eigen::Matrix<double, N, 1>::Ones()));
  EXPECT_TRUE(obs.U().template triangularView<Eigen::StrictlyLower>().toDenseMatrix().isZero(0.0));
  EXPECT_GE(obs.D().minCoeff(), 0.0);
  EXPECT_EQ(obs.used(), N);
}

TEST(FuzzyObserver, StatesPastThoseInUseCostNothingAndChangeNothing) {
  // 5 of 12 states in use: the filter is the 5-state filter, bit for bit,
  // whatever h says of the other 7; a block renewed past them joins exactly.
  sim::Rng rng(18);
  FuzzyObserverN<12, 0> big;
  FuzzyObserverN<5, 0> small;
  const Eigen::Matrix<double, 5, 5> P5 = random_spd_n<5>(rng);
  Eigen::Matrix<double, 12, 12> P12 = Eigen::Matrix<double, 12, 12>::Zero();
  P12.topLeftCorner<5, 5>() = P5;
  const Eigen::Matrix<double, 5, 1> x5 = random_vector<5>(rng);
  Eigen::Matrix<double, 12, 1> x12 = Eigen::Matrix<double, 12, 1>::Zero();
  x12.head<5>() = x5;
  ASSERT_EQ(big.reset(x12, P12), Status::kOk);
  ASSERT_EQ(small.reset(x5, P5), Status::kOk);
  EXPECT_EQ(big.used(), 5);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Matrix<double, 12, 1> h = random_vector<12>(rng);
    const double y = rng.normal();
    ASSERT_EQ(big.update(h, y, FuzzyObserverParams{0.1, 1.0, Vec3::Zero()}), Status::kOk);
    ASSERT_EQ(small.update(h.head<5>(), y, FuzzyObserverParams{0.1, 1.0, Vec3::Zero()}), Status::kOk);
  }
  EXPECT_EQ(big.used(), 5);
  using V5 = Eigen::Matrix<double, 5, 1>;
  using M5 = Eigen::Matrix<double, 5, 5>;
  EXPECT_EQ(V5(big.state().head<5>()), small.state());
  EXPECT_EQ(M5(big.covariance().topLeftCorner<5, 5>()), small.covariance());
  EXPECT_TRUE(big.covariance().rightCols<7>().isZero(0.0));
  const Eigen::Matrix<double, 12, 12> before = big.covariance();
  ASSERT_EQ(big.renew_block<3>(8, Vec3(1.0, 2.0, 3.0)), Status::kOk);
  EXPECT_EQ(big.used(), 11);
  Eigen::Matrix<double, 12, 12> expect = before;
  expect.block<3, 3>(8, 8) = Vec3(1.0, 2.0, 3.0).asDiagonal();
  EXPECT_EQ(big.covariance(), expect);
}

TEST(FuzzyObserver, CopyCarriesTheStatesInUseAndClearsTheRest) {
  sim::Rng rng(19);
  constexpr int N = 10;
  FuzzyObserverN<N, 0> wide;
  FuzzyObserverN<N, 0> narrow;
  ASSERT_EQ(wide.reset(random_vector<N>(rng), random_spd_n<N>(rng)), Status::kOk);
  Eigen::Matrix<double, N, N> P = Eigen::Matrix<double, N, N>::Zero();
  P.topLeftCorner<4, 4>() = random_spd_n<4>(rng);
  Eigen::Matrix<double, N, 1> x = Eigen::Matrix<double, N, 1>::Zero();
  x.head<4>() = random_vector<4>(rng);
  ASSERT_EQ(narrow.reset(x, P), Status::kOk);
  ASSERT_EQ(narrow.used(), 4);
  FuzzyObserverN<N, 0> copy = wide;  // all N in use
  copy = narrow;                     // back to 4: the other 6 cleared
  EXPECT_EQ(copy.used(), 4);
  EXPECT_EQ(copy.U(), narrow.U());
  EXPECT_EQ(copy.D(), narrow.D());
  EXPECT_EQ(copy.state(), narrow.state());
  EXPECT_EQ(copy.covariance(), narrow.covariance());
}

TEST(FuzzyObserver, ProjectedCovarianceIsAPAt) {
  sim::Rng rng(20);
  constexpr int N = 9;
  FuzzyObserverN<N, 0> obs;
  Eigen::Matrix<double, N, N> P = Eigen::Matrix<double, N, N>::Zero();
  P.topLeftCorner<7, 7>() = random_spd_n<7>(rng);  // two unused states
  ASSERT_EQ(obs.reset(Eigen::Matrix<double, N, 1>::Zero(), P), Status::kOk);
  Eigen::Matrix<double, 2, N> A;
  for (int k = 0; k < 2 * N; ++k) A.data()[k] = rng.normal();
  const Eigen::Matrix2d expect = A * obs.covariance() * A.transpose();
  EXPECT_LT((obs.projected_covariance<2>(A) - expect).cwiseAbs().maxCoeff(), 1e-13 * expect.cwiseAbs().maxCoeff());
}

// The innovation gate's quantity (OnboardCalibrator): rows with independent
// noise alpha processed in turn with W = 0 give, summed, each row's
// z^2 / (alpha + h^T P- h) = z^T (A P A^T + alpha I)^-1 z of the rows together.
TEST(FuzzyObserver, SequentialNisTermsAddUpToTheJointNis) {
  sim::Rng rng(22);
  constexpr int N = 9;
  Eigen::Matrix<double, N, N> P = Eigen::Matrix<double, N, N>::Zero();
  P.topLeftCorner<7, 7>() = random_spd_n<7>(rng);  // two unused states
  Eigen::Matrix<double, N, 1> x0 = Eigen::Matrix<double, N, 1>::Zero();
  x0.head<7>() = random_vector<7>(rng);
  const FuzzyObserverParams p{0.3, 1.0, Vec3::Zero()};
  for (int trial = 0; trial < 20; ++trial) {
    FuzzyObserverN<N, 0> obs;
    ASSERT_EQ(obs.reset(x0, P), Status::kOk);
    Eigen::Matrix<double, 3, N> A;
    for (int k = 0; k < 3 * N; ++k) A.data()[k] = rng.normal();
    const Vec3 y = random_vector<3>(rng) * static_cast<double>(trial + 1);
    const Vec3 z = y - A * x0;
    const Mat3 S = A * P * A.transpose() + p.alpha * Mat3::Identity();
    const double joint = z.dot(S.ldlt().solve(z));
    double sum = 0.0;
    for (int r = 0; r < 3; ++r) {
      double term = -1.0;
      ASSERT_EQ(obs.update(A.row(r).transpose(), y(r), p, &term), Status::kOk);
      EXPECT_GE(term, 0.0);
      sum += term;
    }
    EXPECT_NEAR(sum, joint, 1e-12 * joint) << trial;
  }
}

TEST(FuzzyObserver, TwoTangentRowsEqualTheThreeRowsOfAUnitVectorResidual) {
  // The onboard filter (W = 0) processes a marker's rows projected on the plane
  // orthogonal to e*: with isotropic noise alpha this is the same update as the
  // three rows of (11), since H has no component along e*.
  sim::Rng rng(21);
  constexpr int N = 8;
  FuzzyObserverN<N, 0> three;
  ASSERT_EQ(three.reset(Eigen::Matrix<double, N, 1>::Zero(), random_spd_n<N>(rng) * 1e-6), Status::kOk);
  FuzzyObserverN<N, 0> two = three;
  const FuzzyObserverParams p{1e-10, 1e-10, Vec3::Zero()};
  for (int m = 0; m < 30; ++m) {
    const Vec3 e = random_vector<3>(rng).normalized();
    const Eigen::Matrix<double, 3, 2> B = tangent_basis(e);
    Eigen::Matrix<double, 2, N> Ht;
    for (int k = 0; k < 2 * N; ++k) Ht.data()[k] = rng.normal();
    const Eigen::Matrix<double, 3, N> H3 = B * Ht;  // no component along e
    const Vec2 yt = random_vector<2>(rng) * 1e-5;
    const Vec3 y3 = B * yt - 0.5 * yt.squaredNorm() * e;  // the second-order residual along e*
    for (int r = 0; r < 3; ++r) ASSERT_EQ(three.update(H3.row(r).transpose(), y3(r), p), Status::kOk);
    for (int r = 0; r < 2; ++r) ASSERT_EQ(two.update(Ht.row(r).transpose(), yt(r), p), Status::kOk);
  }
  EXPECT_LT((two.state() - three.state()).norm(), 1e-12 * three.state().norm());
  EXPECT_LT(max_rel(two, three.covariance()), 1e-12);
}

TEST(FuzzyObserver, ProcessNoiseAddsToThetaOnlyAsTheDenseFormula) {
  // Time update of a random-walk theta (docs/tracking.md): P + diag(q) on the
  // theta block, at T0 = 3 in the middle of 8 states, after updates that
  // correlate everything; the mean stays.
  sim::Rng rng(41);
  FuzzyObserverN<8, 3> obs;
  ASSERT_EQ(obs.reset(random_vector<8>(rng), random_spd_n<8>(rng)), Status::kOk);
  for (int i = 0; i < 6; ++i) {
    ASSERT_EQ(obs.update(random_vector<8>(rng), rng.normal(), FuzzyObserverParams{0.1, 1.0, Vec3::Zero()}), Status::kOk);
  }
  const Eigen::Matrix<double, 8, 8> before = obs.covariance();
  const Eigen::Matrix<double, 8, 1> x = obs.state();
  const Vec3 q(0.3, 0.0, 2.5);
  ASSERT_EQ(obs.add_process_noise(q), Status::kOk);
  Eigen::Matrix<double, 8, 8> expect = before;
  expect.block<3, 3>(3, 3) += q.asDiagonal();
  EXPECT_LT(max_rel(obs, expect), 1e-13);
  EXPECT_EQ(obs.state(), x);
  // U stays unit upper triangular.
  for (int j = 0; j < 8; ++j) {
    EXPECT_EQ(obs.U()(j, j), 1.0);
    for (int i = j + 1; i < 8; ++i) EXPECT_EQ(obs.U()(i, j), 0.0);
  }
  EXPECT_EQ(obs.add_process_noise(Vec3(-1.0, 0.0, 0.0)), Status::kBadParameter);
  EXPECT_EQ(obs.add_process_noise(Vec3(NAN, 0.0, 0.0)), Status::kNonFinite);
  EXPECT_LT(max_rel(obs, expect), 1e-13);  // refused: unchanged
}

TEST(FuzzyObserver, ProcessNoiseThenUpdateEqualsTheDenseKalmanFilter) {
  // A random walk observed in noise, the U-D filter against the covariance form
  // with the prediction P + q, over 200 steps.
  sim::Rng rng(42);
  FuzzyObserverN<3> obs;
  ASSERT_EQ(obs.reset(Vec3::Zero(), Mat3::Identity()), Status::kOk);
  DenseFuzzyObserver ref{Vec3::Zero(), Mat3::Identity()};
  const Vec3 q(1e-3, 2e-3, 0.0);
  const FuzzyObserverParams p{0.05, 1.0, Vec3::Zero()};
  for (int k = 0; k < 200; ++k) {
    ASSERT_EQ(obs.add_process_noise(q), Status::kOk);
    ref.P += Mat3(q.asDiagonal());
    const Vec3 h(rng.normal(), rng.normal(), rng.normal());
    const double y = rng.normal();
    ASSERT_EQ(obs.update(h, y, p), Status::kOk);
    ref.update(h, y, p);
  }
  EXPECT_LT((obs.covariance() - ref.P).cwiseAbs().maxCoeff(), 1e-12 * ref.P.cwiseAbs().maxCoeff());
  EXPECT_LT((obs.theta() - ref.theta).cwiseAbs().maxCoeff(), 1e-10);
}
