// The per-variant outcomes (ExperimentResult::variants) and their CSV
// (write_variants_csv): one record per tracker count and variant, every method
// in the table's order, consistent with the table rows computed from the same
// variants, and a CSV that reads back to the same numbers.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "calib/ground/estimators.hpp"
#include "calib/ground/experiment.hpp"
#include "calib/ground/monte_carlo.hpp"
#include "calib/ground/report.hpp"
#include "calib/ground/unknown_experiment.hpp"
#include "calib/sim/scenario.hpp"

using namespace calib;
using namespace calib::ground;

namespace {

sim::ScenarioConfig scenario(const std::string& file) {
  return sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/" + file);
}

ExperimentOptions small_run(std::vector<int> n_st, bool referencing) {
  ExperimentOptions opt;
  opt.runs = 3;
  opt.n_st = std::move(n_st);
  opt.threads = 2;
  opt.referencing = referencing;
  opt.progress = false;
  return opt;
}

const TableRow& row_of(const std::vector<TableRow>& rows, const std::string& method, int n_st) {
  for (const TableRow& r : rows)
    if (r.method == method && r.n_st == n_st) return r;
  throw std::runtime_error("no row " + method);
}

// The table's mean of a method's errors, recomputed from the records.
Vec3 mean_error(const ExperimentResult& r, std::size_t method, int n_st) {
  std::vector<Vec3> e;
  for (const VariantOutcome& v : r.variants)
    if (v.n_st == n_st) e.push_back(v.methods[method].error_arcsec);
  return statistics(e).mean;
}

std::vector<std::vector<std::string>> read_csv(const std::string& path, std::vector<std::string>* comments) {
  std::ifstream f(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind('#', 0) == 0) {
      comments->push_back(line);
      continue;
    }
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    rows.push_back(cells);
  }
  return rows;
}

std::size_t column(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

}  // namespace

TEST(Variants, KnownMarkerRecordsAgreeWithTheTable) {
  const ExperimentResult r = run_known_marker_experiment(scenario("table3.toml"), small_run({1, 3}, false));
  EXPECT_EQ(r.methods, method_names(kKnownMarkerEstimators));
  ASSERT_EQ(r.variants.size(), 6u);
  for (std::size_t k = 0; k < r.variants.size(); ++k) {
    const VariantOutcome& v = r.variants[k];
    EXPECT_EQ(v.n_st, k < 3 ? 1 : 3);
    EXPECT_EQ(v.variant, k % 3);
    ASSERT_EQ(v.methods.size(), r.methods.size());
    EXPECT_GT(v.theta_true_arcsec.norm(), 1.0);  // theta ~ N(0, 10'): never ~0 in three draws
    ASSERT_TRUE(v.bound_sigma_arcsec.has_value());
    for (std::size_t i = 0; i < r.methods.size(); ++i) {
      const MethodOutcome& m = v.methods[i];
      const std::string& name = r.methods[i];
      // lsq_once claims no calibrated covariance; the others do; only the flight task rejects markers.
      EXPECT_EQ(m.sigma_arcsec.has_value(), name != "lsq_once") << name;
      EXPECT_EQ(m.iterations.has_value(), name == "lsq_iterated") << name;
      EXPECT_EQ(m.rejected.has_value(), name == "paper_observer" || name == "onboard") << name;
      if (m.sigma_arcsec) {
        EXPECT_TRUE((m.sigma_arcsec->array() > 0.0).all()) << name;
      }
      if (m.iterations) {
        EXPECT_GE(*m.iterations, 1) << name;
      }
      EXPECT_FALSE(m.referencing_error_m.has_value());
    }
  }
  for (const int n_st : {1, 3}) {
    for (std::size_t i = 0; i < r.methods.size(); ++i) {
      EXPECT_EQ(mean_error(r, i, n_st), row_of(r.calibration, r.methods[i], n_st).mean) << r.methods[i];
    }
  }
}

TEST(Variants, UnknownMarkerRecordsCarryTheSolverAndTheReferencing) {
  const UnknownExperimentResult u = run_unknown_marker_experiment(scenario("table1.toml"), small_run({1}, true));
  const ExperimentResult& r = u.table;
  EXPECT_EQ(r.methods, method_names(kUnknownMarkerEstimators));
  ASSERT_EQ(r.variants.size(), 3u);
  const std::size_t ba = 2;
  ASSERT_EQ(r.methods[ba], "bundle_adjustment");
  int converged = 0;
  for (const VariantOutcome& v : r.variants) {
    ASSERT_TRUE(v.methods[ba].iterations.has_value());
    converged += v.methods[ba].converged.value_or(false);
    for (const MethodOutcome& m : v.methods) EXPECT_TRUE(m.referencing_error_m.has_value());
  }
  ASSERT_EQ(u.solvers.size(), 1u);
  EXPECT_EQ(converged, u.solvers[0].converged);  // the tally printed beside Table 1, from the same variants
  for (std::size_t i = 0; i < r.methods.size(); ++i) {
    EXPECT_EQ(mean_error(r, i, 1), row_of(r.calibration, r.methods[i], 1).mean) << r.methods[i];
  }
}

TEST(Variants, CsvReadsBackToTheRecords) {
  const ExperimentResult r = run_known_marker_experiment(scenario("table3.toml"), small_run({1}, true));
  const std::string path = testing::TempDir() + "calib_variants.csv";
  write_variants_csv(path, r, "# program: test\n# seed: 1\n");
  std::vector<std::string> comments;
  const auto rows = read_csv(path, &comments);
  EXPECT_EQ(comments, (std::vector<std::string>{"# program: test", "# seed: 1"}));
  ASSERT_EQ(rows.size(), 1 + r.variants.size());
  const std::vector<std::string>& h = rows[0];
  EXPECT_EQ(h.size(), 5 + r.methods.size() * 12 + 3);  // 3 err, 3 sigma, 3 counts, 3 referencing; the bound
  for (const auto& row : rows) EXPECT_EQ(row.size(), h.size());
  for (std::size_t k = 0; k < r.variants.size(); ++k) {
    const VariantOutcome& v = r.variants[k];
    const std::vector<std::string>& c = rows[k + 1];
    EXPECT_EQ(c[column(h, "variant")], std::to_string(v.variant));
    EXPECT_EQ(std::strtod(c[column(h, "theta2_true_arcsec")].c_str(), nullptr), v.theta_true_arcsec(1));
    for (std::size_t i = 0; i < r.methods.size(); ++i) {
      const std::string& m = r.methods[i];
      const MethodOutcome& o = v.methods[i];
      EXPECT_EQ(std::strtod(c[column(h, m + "_err3_arcsec")].c_str(), nullptr), o.error_arcsec(2)) << m;
      EXPECT_EQ(std::strtod(c[column(h, m + "_ref_err_z_m")].c_str(), nullptr), (*o.referencing_error_m)(2)) << m;
      const std::string& sigma = c[column(h, m + "_sigma1_arcsec")];
      if (o.sigma_arcsec) {
        EXPECT_EQ(std::strtod(sigma.c_str(), nullptr), (*o.sigma_arcsec)(0)) << m;
      } else {
        EXPECT_EQ(sigma, "") << m;
      }
      const std::string& rej = c[column(h, m + "_rejected")];
      EXPECT_EQ(rej, o.rejected ? std::to_string(*o.rejected) : "") << m;
    }
    EXPECT_EQ(std::strtod(c[column(h, "bound_sigma1_arcsec")].c_str(), nullptr), (*v.bound_sigma_arcsec)(0));
  }
  std::remove(path.c_str());
}

TEST(Variants, AblationRecordsEveryFilterVariantWithItsP) {
  ExperimentOptions opt = small_run({1}, false);
  opt.runs = 2;
  const ExperimentResult r = run_observer_ablation(scenario("table3.toml"), opt);
  ASSERT_EQ(r.variants.size(), 2u);
  EXPECT_EQ(r.calibration.size(), 2 * r.methods.size());  // a row and its "(P)" row per filter variant
  for (const VariantOutcome& v : r.variants) {
    EXPECT_FALSE(v.bound_sigma_arcsec.has_value());
    for (const MethodOutcome& m : v.methods) {
      EXPECT_TRUE(m.sigma_arcsec.has_value());
      EXPECT_TRUE(m.rejected.has_value());
    }
  }
  for (std::size_t i = 0; i < r.methods.size(); ++i) {
    EXPECT_EQ(mean_error(r, i, 1), row_of(r.calibration, r.methods[i], 1).mean) << r.methods[i];
  }
}
