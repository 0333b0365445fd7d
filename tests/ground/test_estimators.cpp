// The estimator tables (ground/estimators.hpp): every estimator registered
// once under its own name, and every report lists each registered estimator
// once, in the table's order, beside the reference rows.
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include "calib/ground/estimators.hpp"
#include "calib/ground/experiment.hpp"
#include "calib/ground/paper_reference.hpp"
#include "calib/ground/unknown_experiment.hpp"
#include "calib/sim/scenario.hpp"

using namespace calib;
using namespace calib::ground;

namespace {

sim::ScenarioConfig scenario(const std::string& file) {
  return sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/" + file);
}

std::vector<std::string> methods(const std::vector<TableRow>& rows) {
  std::vector<std::string> out;
  for (const auto& r : rows) out.push_back(r.method);
  return out;
}

std::vector<std::string> plus(std::vector<std::string> v, const std::vector<std::string>& more) {
  v.insert(v.end(), more.begin(), more.end());
  return v;
}

ExperimentOptions small_run() {
  ExperimentOptions opt;
  opt.runs = 2;
  opt.n_st = {1};
  opt.threads = 1;
  opt.referencing = true;
  opt.progress = false;
  return opt;
}

}  // namespace

TEST(Estimators, EveryNameOnceAndNoneAReferenceRow) {
  std::vector<std::string> unknown_rows = method_names(kUnknownMarkerEstimators);
  for (const auto& e : kUnknownMarkerEstimators) {
    if (e.covariance_row != nullptr) unknown_rows.emplace_back(e.covariance_row);
  }
  for (const auto& names : {method_names(kKnownMarkerEstimators), unknown_rows}) {
    ASSERT_FALSE(names.empty());
    const std::set<std::string> unique(names.begin(), names.end());
    EXPECT_EQ(unique.size(), names.size());
    EXPECT_EQ(unique.count(kBoundRow), 0u);
    EXPECT_EQ(unique.count(kTrueAlignmentRow), 0u);
    EXPECT_EQ(unique.count(""), 0u);
  }
  for (const auto& e : kKnownMarkerEstimators) EXPECT_NE(e.estimate, nullptr) << e.name;
  for (const auto& e : kUnknownMarkerEstimators) EXPECT_NE(e.estimate, nullptr) << e.name;
  EXPECT_STREQ(estimator_name(kUnknownMarkerEstimators, "bundle_adjustment"), "bundle_adjustment");
}

TEST(Estimators, ThePapersTwoMethodsAreRegisteredForEveryTable) {
  // The paper publishes its LSQ and its observer: two of our estimators per table and tracker count.
  for (int table = 1; table <= 5; ++table) {
    const std::vector<std::string> names =
        table <= 2 ? method_names(kUnknownMarkerEstimators) : method_names(kKnownMarkerEstimators);
    for (const int n_st : {1, 3}) {
      int published = 0;
      for (const auto& name : names) published += paper_row(table, name, n_st).has_value();
      EXPECT_EQ(published, 2) << "table " << table << " N_ST " << n_st;
    }
  }
}

TEST(Estimators, KnownMarkerReportListsEachEstimatorOnce) {
  const ExperimentResult r = run_known_marker_experiment(scenario("table3.toml"), small_run());
  const std::vector<std::string> names = method_names(kKnownMarkerEstimators);
  EXPECT_EQ(methods(r.calibration), plus(names, {kBoundRow}));
  EXPECT_EQ(methods(r.referencing), names);
  for (const auto& row : r.calibration) EXPECT_EQ(row.n, 2) << row.method;
  for (const auto& row : r.referencing) EXPECT_EQ(row.n, 2) << row.method;
}

TEST(Estimators, UnknownMarkerReportListsEachEstimatorOnce) {
  const UnknownExperimentResult r = run_unknown_marker_experiment(scenario("table1.toml"), small_run());
  const std::vector<std::string> names = method_names(kUnknownMarkerEstimators);
  std::vector<std::string> covariance_rows, solvers;
  for (const auto& e : kUnknownMarkerEstimators) {
    if (e.covariance_row != nullptr) covariance_rows.emplace_back(e.covariance_row);
    if (e.reports_solver) solvers.emplace_back(e.name);
  }
  EXPECT_EQ(methods(r.table.calibration), plus(plus(names, {kBoundRow}), covariance_rows));
  EXPECT_EQ(methods(r.table.referencing), plus(names, {kTrueAlignmentRow, kBoundRow}));
  EXPECT_EQ(methods(r.area_markers), plus(names, {kBoundRow}));
  EXPECT_EQ(methods(r.area_markers_rms), plus(names, {kBoundRow}));
  std::vector<std::string> tallied;
  for (const auto& t : r.solvers) tallied.push_back(t.method);
  EXPECT_EQ(tallied, solvers);
  for (std::size_t i = 0; i < names.size(); ++i) EXPECT_EQ(r.table.calibration[i].n, 2) << names[i];
}
