#pragma once
// Monte Carlo experiments over a scenario: every estimator on the same
// variants, summarised as the paper's tables summarise them.
#include <cstdint>
#include <string>
#include <vector>

#include "calib/core/types.hpp"
#include "calib/sim/config.hpp"

namespace calib::ground {

struct TableRow {
  std::string method;
  int n_st{1};
  Vec3 mean{Vec3::Zero()};
  Vec3 std{Vec3::Zero()};
  int n{0};             // variants in the statistics
  std::string units;    // "arcsec" or "m"
};

// An estimator's row: mean and sample std of its errors.
TableRow error_row(const std::string& method, int n_st, const std::vector<Vec3>& errors, const std::string& units);

// A predicted row: zero mean, the root of the variances averaged over the
// variants in the std columns.
TableRow variance_row(const std::string& method, int n_st, const std::vector<Vec3>& variances,
                      const std::string& units);

struct ExperimentOptions {
  int runs{100};
  std::uint64_t seed{1};
  int threads{0};                 // 0: all cores
  std::vector<int> n_st{1, 3};    // tracker counts to run
  bool referencing{false};        // also geo-reference the object after each calibration
  bool progress{true};
};

struct ExperimentResult {
  std::string scenario;
  std::vector<TableRow> calibration;   // arcsec
  std::vector<TableRow> referencing;   // metres (if requested)
  double wall_s{0.0};
};

// Known markers (Tables 3, 4, 5): a row per estimator of kKnownMarkerEstimators
// (ground/estimators.hpp) and the bound, for every tracker count. Residual
// theta errors rot_log(C_EK(true) C_EK(est)^T) in arcsec; geo-referencing
// errors r(est) - r(true) in J, metres (a row per estimator).
ExperimentResult run_known_marker_experiment(const sim::ScenarioConfig& cfg, const ExperimentOptions& opt);

// Which ingredient of the onboard filter matters (docs/onboard_filter.md): the
// flight task replayed with variants of its configuration, from the paper's
// observer to the flight default. Rows are named after the variant; a row
// "<variant> (P)" follows each, its std columns the root of the mean variance
// the filter's P claims (zero mean columns).
std::vector<TableRow> run_observer_ablation(const sim::ScenarioConfig& cfg, const ExperimentOptions& opt);

}  // namespace calib::ground
