// The structured weighted batch (nuisances eliminated blockwise) against the
// dense solve it replaced: R = A A^T + blockdiag(reading) formed in full and
// factorised, here only as the reference.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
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

double max_rel(const Mat3& a, const Mat3& ref) {
  double m = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m = std::max(m, std::abs(a(i, j) - ref(i, j)) / std::sqrt(ref(i, i) * ref(j, j)));
  return m;
}

}  // namespace

TEST(WeightedBatch, Explore) {
  for (const char* file : {"table3_all16.toml", "table3.toml", "table5.toml"}) {
    for (int n_st : {1, 3}) {
      const sim::ScenarioConfig cfg = scenario(file, n_st);
      const sim::Simulator simulator(cfg);
      const SensorNoise noise = sensor_noise(cfg);
      for (std::uint64_t k = 0; k < 3; ++k) {
        const sim::VariantData v = simulator.run_variant(cfg.seed, k);
        const CalibrationData d = assemble(v);
        for (const Mat3& C : {v.C_EK_model, v.truth.C_EK}) {
          const KnownMarkerRows rs = linearise_known_markers(d, C, noise);
          const WeightedNormalEquations s = weighted_normal_equations(rs);
          const WeightedNormalEquations dd = dense_normal_equations<double>(rs);
          const WeightedNormalEquations dl = dense_normal_equations<long double>(rs);
          const Mat3 Ps = s.information.inverse(), Pd = dd.information.inverse(), Pl = dl.information.inverse();
          const Vec3 ts = s.information.ldlt().solve(s.b), td = dd.information.ldlt().solve(dd.b),
                     tl = dl.information.ldlt().solve(dl.b);
          std::printf("%s %d %lu  N s-l %.2e d-l %.2e s-d %.2e | P s-l %.2e d-l %.2e | step s-l %.2e d-l %.2e | chi %.3e %.3e\n",
                      file, n_st, k, max_rel(s.information, dl.information), max_rel(dd.information, dl.information),
                      max_rel(s.information, dd.information), max_rel(Ps, Pl), max_rel(Pd, Pl),
                      (ts - tl).norm() / tl.norm(), (td - tl).norm() / tl.norm(),
                      (s.chi_square - dl.chi_square) / dl.chi_square, (dd.chi_square - dl.chi_square) / dl.chi_square);
        }
      }
    }
  }
}
