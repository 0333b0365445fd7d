// The structured weighted batch (nuisances eliminated blockwise) against the
// dense solve it replaced: R = A A^T + blockdiag(reading) formed in full and
// factorised, here only as the reference.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <string>

#include "calib/core/rotations.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/known_marker_lsq.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

using namespace calib;
using namespace calib::ground;

namespace {

sim::ScenarioConfig scenario(const std::string& file, int n_st) {
  sim::ScenarioConfig cfg = sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/" + file);
  cfg.star_tracker.count = n_st;
  return cfg;
}

// The dense form: the shared errors' sensitivities side by side in A (6
// columns per image, 3 per marker, 1 focal), R formed and factorised.
template <class Scalar>
WeightedNormalEquations dense_normal_equations(const KnownMarkerRows& rs) {
  using Mat = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  const auto n = static_cast<Eigen::Index>(2 * rs.rows.size());
  const Eigen::Index cols = 6 * Eigen::Index{rs.n_images} + 3 * Eigen::Index{rs.n_markers} + 1;
  Mat A = Mat::Zero(n, cols);
  Mat R = Mat::Zero(n, n);
  Mat H(n, 3);
  Mat z(n, 1);
  for (std::size_t k = 0; k < rs.rows.size(); ++k) {
    const SightingRows& r = rs.rows[k];
    const auto i = static_cast<Eigen::Index>(2 * k);
    A.block(i, 6 * Eigen::Index{r.image}, 2, 6) = r.image_errors.cast<Scalar>();
    A.block(i, 6 * Eigen::Index{rs.n_images} + 3 * Eigen::Index{r.marker}, 2, 3) = r.marker_error.cast<Scalar>();
    A.block(i, cols - 1, 2, 1) = r.focal_error.cast<Scalar>();
    R.block(i, i, 2, 2) = r.reading.cast<Scalar>();
    H.middleRows(i, 2) = r.H.cast<Scalar>();
    z.middleRows(i, 2) = r.z.cast<Scalar>();
  }
  R += A * A.transpose();
  const Eigen::LLT<Mat> llt(R);
  EXPECT_EQ(llt.info(), Eigen::Success);
  const Mat Hw = llt.matrixL().solve(H);
  const Mat zw = llt.matrixL().solve(z);
  WeightedNormalEquations out;
  out.information = (Hw.transpose() * Hw).template cast<double>();
  out.b = (Hw.transpose() * zw).template cast<double>();
  out.chi_square = static_cast<double>((zw.transpose() * zw)(0, 0));
  out.rows = static_cast<int>(n);
  return out;
}

// A matrix against its reference, entry by entry relative to the reference's
// scale there: |a_ij - r_ij| / sqrt(r_ii r_jj).
double relative_difference(const Mat3& a, const Mat3& ref) {
  double worst = 0.0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      worst = std::max(worst, std::abs(a(i, j) - ref(i, j)) / std::sqrt(ref(i, i) * ref(j, j)));
  return worst;
}

// Gauss-Newton as lsq_iterated runs it, on the dense normal equations.
BatchEstimate dense_lsq_iterated(const CalibrationData& d, const SensorNoise& noise) {
  BatchEstimate out;
  out.C_EK = d.C_EK_model;
  for (int it = 0; it < 20; ++it) {
    const WeightedNormalEquations w = dense_normal_equations<double>(linearise_known_markers(d, out.C_EK, noise));
    const Vec3 step = w.information.ldlt().solve(w.b);
    out.C_EK = orthonormalize(rot_exp(step) * out.C_EK);
    out.covariance = w.information.inverse();
    out.iterations = it + 1;
    if (step.norm() < 1e-12) {
      out.converged = true;
      break;
    }
  }
  out.theta = rot_log(out.C_EK * d.C_EK_model.transpose());
  return out;
}

struct Case {
  const char* file;
  int n_st;
};
// All 16 markers (the campaign of the timing target), and Table 5's 1-deg theta.
constexpr Case kCases[] = {{"table3_all16.toml", 1}, {"table3_all16.toml", 3}, {"table5.toml", 1}};
constexpr double kTolerance = 1e-12;

}  // namespace

TEST(WeightedBatch, StructuredNormalEquationsEqualTheDenseOnes) {
  for (const Case& c : kCases) {
    const sim::ScenarioConfig cfg = scenario(c.file, c.n_st);
    const sim::Simulator simulator(cfg);
    const SensorNoise noise = sensor_noise(cfg);
    for (std::uint64_t k = 0; k < 2; ++k) {
      const sim::VariantData v = simulator.run_variant(cfg.seed, k);
      const CalibrationData d = assemble(v);
      // At the model (the first iteration) and at the truth (the bound).
      for (const Mat3& C_EK : {v.C_EK_model, v.truth.C_EK}) {
        const KnownMarkerRows rows = linearise_known_markers(d, C_EK, noise);
        ASSERT_GT(rows.n_images, 1);
        ASSERT_GT(rows.n_markers, 1);
        const WeightedNormalEquations s = weighted_normal_equations(rows);
        const WeightedNormalEquations r = dense_normal_equations<double>(rows);
        const std::string where = std::string(c.file) + " N_ST " + std::to_string(c.n_st) + " variant " +
                                  std::to_string(k);
        EXPECT_EQ(s.rows, r.rows);
        EXPECT_LT(relative_difference(s.information, r.information), kTolerance) << where;
        EXPECT_LT(relative_difference(s.information.inverse(), r.information.inverse()), kTolerance) << where;
        EXPECT_NEAR(s.chi_square, r.chi_square, kTolerance * r.chi_square) << where;
        // |b_i| <= sqrt(N_ii chi^2) (Cauchy-Schwarz in the metric R^-1): b's scale.
        for (int i = 0; i < 3; ++i) {
          EXPECT_NEAR(s.b(i), r.b(i), kTolerance * std::sqrt(r.information(i, i) * r.chi_square)) << where;
        }
      }
    }
  }
}

TEST(WeightedBatch, GaussNewtonEqualsTheDenseSolve) {
  for (const Case& c : kCases) {
    const sim::ScenarioConfig cfg = scenario(c.file, c.n_st);
    const sim::Simulator simulator(cfg);
    const SensorNoise noise = sensor_noise(cfg);
    const sim::VariantData v = simulator.run_variant(cfg.seed, 1);
    const CalibrationData d = assemble(v);
    const BatchEstimate s = lsq_iterated(d, noise);
    const BatchEstimate r = dense_lsq_iterated(d, noise);
    ASSERT_TRUE(s.converged);
    ASSERT_TRUE(r.converged);
    EXPECT_EQ(s.iterations, r.iterations) << c.file;
    EXPECT_LT((s.theta - r.theta).norm(), kTolerance * r.theta.norm()) << c.file;
    EXPECT_LT(relative_difference(s.covariance, r.covariance), kTolerance) << c.file;
  }
}

TEST(WeightedBatch, ChiSquareIsTheWhitenedResidual) {
  // One sighting alone: R is its 2x2 block plus the shared errors' outer
  // products, written out here by hand.
  const sim::ScenarioConfig cfg = scenario("table3.toml", 1);
  const sim::VariantData v = sim::Simulator(cfg).run_variant(cfg.seed, 0);
  const SensorNoise noise = sensor_noise(cfg);
  KnownMarkerRows rows = linearise_known_markers(assemble(v), v.C_EK_model, noise);
  rows.rows.resize(1);
  rows.n_images = 1;
  rows.n_markers = 1;
  const SightingRows& r = rows.rows[0];
  const Eigen::Matrix2d R = r.reading + r.image_errors * r.image_errors.transpose() +
                            r.marker_error * r.marker_error.transpose() + r.focal_error * r.focal_error.transpose();
  const WeightedNormalEquations w = weighted_normal_equations(rows);
  const Eigen::Matrix2d Ri = R.inverse();
  EXPECT_NEAR(w.chi_square, r.z.dot(Ri * r.z), 1e-9 * r.z.dot(Ri * r.z));
  const Mat3 N = r.H.transpose() * Ri * r.H;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(w.information(i, j), N(i, j), 1e-9 * std::sqrt(N(i, i) * N(j, j)));
  EXPECT_EQ(w.rows, 2);
}
