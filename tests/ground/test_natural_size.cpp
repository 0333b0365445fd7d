// Accuracy at its natural size: the estimators' errors against the bound, with
// tolerances from the sampling error of the number of variants run, not fixed
// wide limits.
//
// Statistics used. Per variant k and axis i the error is normalised by the
// bound of that variant, u = e_i / sqrt(B_ii): for an efficient estimator u is
// N(0, 1). Over n variants:
//   - the sample mean of u has standard deviation 1/sqrt(n);
//   - the sample standard deviation s of u has standard deviation
//     ~ 1/sqrt(2 (n - 1)) (Gaussian errors);
// each is asserted within 3.5 of its standard deviations (a false alarm
// about once in 2000 checks; the runs are seeded, so a pass is reproducible).
#include <gtest/gtest.h>

#include <cmath>

#include "calib/core/rotations.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/georeference.hpp"
#include "calib/ground/known_marker_lsq.hpp"
#include "calib/ground/monte_carlo.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

using namespace calib;
using namespace calib::ground;

namespace {

constexpr double kSigmas = 3.5;

sim::ScenarioConfig scenario(const char* file) {
  return sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/" + file);
}

Vec3 normalised(const Vec3& e, const Mat3& cov) { return e.cwiseQuotient(cov.diagonal().cwiseSqrt()); }

// Normalised errors of one variant.
struct NormalisedErrors {
  Vec3 lsq_iterated{Vec3::Zero()};
  Vec3 onboard{Vec3::Zero()};
  Vec3 referencing{Vec3::Zero()};
};

// Sample mean and std of normalised errors against N(0, 1) at n variants.
void expect_standard_normal(const std::vector<NormalisedErrors>& out, Vec3 NormalisedErrors::*field,
                            const std::string& key) {
  const Statistics s = statistics(column(out, field));
  ASSERT_GT(s.n, 1) << key;
  const double tol_mean = kSigmas / std::sqrt(static_cast<double>(s.n));
  const double tol_std = kSigmas / std::sqrt(2.0 * (s.n - 1));
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(s.mean(i)), tol_mean) << key << " axis " << i << ": mean " << s.mean(i);
    EXPECT_NEAR(s.std(i), 1.0, tol_std) << key << " axis " << i;
  }
}

}  // namespace

// Table 3 (known markers, 10-arcmin theta, one tracker). The weighted batch
// solution and the onboard filter with its nuisance states are efficient: their
// errors are the bound's size. Geo-referencing with the onboard C_EK: its error
// beyond the true alignment's is the calibration error carried through the
// referencing geometry, J B J^T (J = d r / d theta by central differences of
// georeference()), of its predicted size too.
TEST(NaturalSize, EfficientEstimatorsAndReferencingAreAtTheBound) {
  constexpr int kRuns = 30;  // mean within 0.64, std within 1 +- 0.46 (of the normalised errors)
  const sim::ScenarioConfig cfg = scenario("table3.toml");
  const sim::Simulator simulator(cfg);
  const SensorNoise noise = sensor_noise(cfg);
  const auto one = [&](std::uint64_t k) {
    NormalisedErrors out;
    const sim::VariantData v = simulator.run_variant(cfg.seed + 500, k);
    const CalibrationData d = assemble(v);
    const Mat3 B = known_marker_bound(assemble_truth(v), v.truth.C_EK, noise);
    const Mat3 C_it = lsq_iterated(d, noise).C_EK;
    const Mat3 C_on =
        replay_task(v, task_config_for(v, make_onboard_config(noise, v.camera_model, v.C_EK_model), noise)).estimate.C_EK;
    out.lsq_iterated = normalised(rotation_difference(C_it, v.truth.C_EK), B);
    out.onboard = normalised(rotation_difference(C_on, v.truth.C_EK), B);

    const sim::VariantData ref = simulator.run_referencing_pass(cfg.seed + 500, k);
    const CalibrationData dref = assemble(ref);
    const std::uint32_t id = ref.referencing_object_id;
    const auto at = [&](const Mat3& C) {
      const auto g = georeference(dref, id, C);
      if (!g) throw std::runtime_error("geo-referencing failed");
      return g->r_J;
    };
    const Vec3 r_true_alignment = at(v.truth.C_EK);
    Mat3 J;
    const double h = 1e-7;  // rad; the map is smooth on the 1e-5 rad scale of the errors
    for (int a = 0; a < 3; ++a) {
      J.col(a) = (at(rot_exp(Vec3::Unit(a) * h) * v.truth.C_EK) - at(rot_exp(Vec3::Unit(a) * -h) * v.truth.C_EK)) /
                 (2.0 * h);
    }
    out.referencing = normalised(at(C_on) - r_true_alignment, J * B * J.transpose());
    return out;
  };
  const auto out = run_monte_carlo(kRuns, 2, one, ProgressOptions{false, ""});
  expect_standard_normal(out, &NormalisedErrors::lsq_iterated, "lsq_iterated");
  expect_standard_normal(out, &NormalisedErrors::onboard, "onboard");
  expect_standard_normal(out, &NormalisedErrors::referencing, "referencing");
}
