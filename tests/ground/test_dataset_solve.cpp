// calib-ground solve on data sets (ground/dataset_solve.hpp): a variant
// exported and read back solves to exactly the estimates the in-process Monte
// Carlo computes for it (write then read is the identity, so bit for bit), the
// example data set solves to its checked-in result, and a gross centroid error
// is flagged by the robust test and left out of the re-solve.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "calib/core/scoring.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/dataset_solve.hpp"
#include "calib/ground/estimators.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/ground/tracking_campaign.hpp"
#include "calib/ground/unknown_experiment.hpp"
#include "calib/sim/dataset.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

using namespace calib;
using namespace calib::ground;
namespace fs = std::filesystem;

namespace {

const std::string kScenarios = CALIB_SCENARIO_DIR;
const std::string kExample = std::string(CALIB_EXAMPLE_DATA_DIR) + "/table3";

bool same_bits(const Mat3& a, const Mat3& b) { return std::memcmp(a.data(), b.data(), sizeof(double) * 9) == 0; }

// The data set through the files: written, then read back.
sim::DataSet through_files(const sim::DataSet& d, const std::string& tag) {
  const std::string dir = (fs::path(::testing::TempDir()) / ("calib_solve_" + tag + std::to_string(getpid()))).string();
  sim::write_dataset(dir, d);
  sim::DataSet back = sim::read_dataset(dir);
  fs::remove_all(dir);
  return back;
}

const MethodSolution& method(const std::vector<MethodSolution>& ms, const std::string& name) {
  for (const auto& m : ms) {
    if (m.method == name) return m;
  }
  throw std::runtime_error("no method " + name);
}

}  // namespace

// What run_known_marker_experiment computes for variant k (the same
// Simulator::run_variant, assemble and estimator table) against solve.
TEST(DataSetSolve, ExportedKnownMarkerVariantSolvesToTheMonteCarloEstimates) {
  sim::ScenarioConfig cfg = sim::load_scenario(kScenarios + "/table3.toml");
  for (const int n_st : {1, 3}) {
    cfg.star_tracker.count = n_st;
    const std::uint64_t seed = 5, k = 2;
    cfg.seed = seed;
    const sim::Simulator simulator(cfg);
    const sim::VariantData v = simulator.run_variant(seed, k);
    const CalibrationData d = assemble(v);
    const SensorNoise noise = sim::sensor_noise(cfg);
    const KnownMarkerVariant in{v, d, noise, cfg.misalignment.sigma_theta_rad};

    const SolveResult r = solve_dataset(through_files(sim::simulate_dataset(cfg, seed, k), "known"));
    ASSERT_TRUE(r.known_markers);
    for (const auto& e : kKnownMarkerEstimators) {
      if (std::string(e.name) != "lsq_iterated" && std::string(e.name) != "onboard") continue;
      const Mat3 C = e.estimate(in).C_EK;
      const MethodSolution& m = method(r.all, e.name);
      EXPECT_TRUE(same_bits(m.C_EK, C)) << e.name << " N_ST " << n_st;
      EXPECT_EQ(*m.error_arcsec, calibration_residual_arcsec(v.truth.C_EK, C)) << e.name;
    }
    EXPECT_TRUE(r.outliers.empty());
  }
}

TEST(DataSetSolve, ExportedUnknownMarkerVariantSolvesToTheMonteCarloBundleAdjustment) {
  sim::ScenarioConfig cfg = sim::load_scenario(kScenarios + "/table1.toml");
  const std::uint64_t seed = cfg.seed, k = 1;
  const sim::Simulator simulator(cfg);
  const sim::VariantData v = simulator.run_variant(seed, k);
  const CalibrationData d = assemble(v);
  const SensorNoise noise = sim::sensor_noise(cfg);
  const UnknownMarkerOptions uopt;
  const UnknownMarkerVariant in{d, v.calibration_marker_ids, noise, uopt.observer, uopt.pairing, uopt.ba};
  const auto& ba = kUnknownMarkerEstimators[2];
  ASSERT_STREQ(ba.name, "bundle_adjustment");
  const EstimatorResult expected = ba.estimate(in);

  const SolveResult r = solve_dataset(through_files(sim::simulate_dataset(cfg, seed, k), "unknown"));
  ASSERT_FALSE(r.known_markers);
  const MethodSolution& m = method(r.all, "bundle_adjustment");
  EXPECT_TRUE(same_bits(m.C_EK, expected.C_EK));
  ASSERT_TRUE(expected.covariance.has_value());
  EXPECT_TRUE(same_bits(m.covariance_rad2, *expected.covariance));
  EXPECT_GT(m.dof, 0);
}

// The checked-in result (data/example/table3.solve.json, written by
// `calib-ground solve data/example/table3 --out data/example/table3.solve`).
TEST(DataSetSolve, TheExampleSolvesToItsCheckedInResult) {
  std::ifstream in(std::string(CALIB_EXAMPLE_DATA_DIR) + "/table3.solve.json");
  ASSERT_TRUE(in) << "no checked-in result";
  const nlohmann::json expected = nlohmann::json::parse(in);
  const SolveResult r = solve_dataset(sim::read_dataset(kExample));
  ASSERT_EQ(expected["methods"].size(), r.all.size());
  for (std::size_t i = 0; i < r.all.size(); ++i) {
    const auto& e = expected["methods"][i];
    const MethodSolution& m = r.all[i];
    EXPECT_EQ(e["method"].get<std::string>(), m.method);
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(e["theta_hat_rad"][a].get<double>(), m.theta_rad(a)) << m.method << " axis " << a;
      EXPECT_EQ(e["sigma_arcsec"][a].get<double>(), m.sigma_arcsec(a)) << m.method << " axis " << a;
    }
    EXPECT_EQ(e["chi_square"].get<double>(), m.chi_square) << m.method;
    EXPECT_EQ(e["dof"].get<int>(), m.dof) << m.method;
    EXPECT_EQ(e["residuals"].size(), m.residuals.size()) << m.method;
  }
  EXPECT_EQ(expected["outliers"].size(), r.outliers.size());
}

// One catalogued sighting moved by 2 mm on the focal plane (a misidentified
// marker): flagged, and the re-solve without it is the solve of the set
// that never had it.
TEST(DataSetSolve, AGrossCentroidErrorIsFlaggedAndLeftOut) {
  sim::DataSet set = sim::read_dataset(kExample);
  std::size_t bad = 0;
  while (set.v.centroids[bad].marker_id != set.v.catalogue.front().marker_id) ++bad;
  const MarkerCentroid original = set.v.centroids[bad];
  set.v.centroids[bad].x_m += 2e-3;
  const SolveResult r = solve_dataset(set);
  ASSERT_EQ(r.outliers.size(), 1u);
  EXPECT_EQ(r.outliers[0], std::make_pair(original.image_id, original.marker_id));
  ASSERT_EQ(r.without_outliers.size(), r.all.size());

  sim::DataSet clean = sim::read_dataset(kExample);
  clean.v.centroids.erase(clean.v.centroids.begin() + static_cast<std::ptrdiff_t>(bad));
  const SolveResult c = solve_dataset(clean);
  for (std::size_t i = 0; i < r.all.size(); ++i) {
    EXPECT_TRUE(same_bits(r.without_outliers[i].C_EK, c.all[i].C_EK)) << r.all[i].method;
    // The gross error had pulled the fit: its chi-square drops without it.
    EXPECT_LT(r.without_outliers[i].chi_square, r.all[i].chi_square) << r.all[i].method;
  }
}

// A variant with a moving theta exported as a data set carries theta at every
// exposure (truth_theta.csv), and `solve` scores each method's track against
// it: the onboard replay's error at each image is the campaign's `constant`
// row for the same variant, bit for bit (calib-ground campaign scores the
// same estimates against the scenario's motion at the same times), and the
// batch's one estimate is scored at every image.
TEST(DataSetSolve, AMovingTruthScoresTheTrackAsTheCampaignDoes) {
  const sim::ScenarioConfig cfg = sim::load_scenario(kScenarios + "/campaign_smoke.toml");
  const sim::DataSet d = through_files(sim::simulate_dataset(cfg, 1, 0), "moving");
  EXPECT_EQ(sim::format_version_for(d), 2);
  ASSERT_FALSE(d.truth_theta.empty());
  const SolveResult r = solve_dataset(d, SolveOptions{});
  const MethodSolution& onboard = method(r.all, "onboard");
  ASSERT_TRUE(onboard.tracking.has_value());

  TrackingCampaignOptions opt;
  opt.runs = 1;
  opt.seed = 1;
  opt.w.clear();
  opt.rw_arcsec_per_sqrt_hour = {1.0};
  const TrackingCampaignResult c = run_tracking_campaign(cfg, opt, "");
  const TrackingMethodResult* constant = nullptr;
  for (const auto& m : c.methods) {
    if (m.name == "constant") constant = &m;
  }
  ASSERT_NE(constant, nullptr);
  EXPECT_EQ(onboard.tracking->n, constant->all.n);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(onboard.tracking->sum_sq(i), constant->all.sum_sq(i)) << i;
  EXPECT_EQ(onboard.tracking->nees_sum, constant->all.nees_sum);

  const MethodSolution& batch = method(r.all, "lsq_iterated");
  ASSERT_TRUE(batch.tracking.has_value());
  EXPECT_EQ(batch.tracking->n, static_cast<long>(d.truth_theta.size()));
  // The truth moves by arcseconds over the set: a constant estimate's error is not its final error.
  EXPECT_GT((batch.tracking->rms_arcsec() - batch.error_arcsec->cwiseAbs()).cwiseAbs().maxCoeff(), 0.1);
}
