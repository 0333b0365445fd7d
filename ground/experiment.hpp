#pragma once
// Monte Carlo experiments over a scenario: every estimator on the same
// variants, summarised as the paper's tables summarise them.
#include <cstdint>
#include <optional>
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

// One variant's outcome of one method, for the per-variant CSV (variants.csv).
struct MethodOutcome {
  Vec3 error_arcsec{Vec3::Zero()};          // rot_log(C_EK(true) C_EK(est)^T), as in the tables
  std::optional<Vec3> sigma_arcsec;         // sqrt(diag) of the covariance the method claims, if it has one
  std::optional<bool> converged;            // iterative solvers
  std::optional<int> iterations;            // iterative solvers
  std::optional<std::uint32_t> rejected;    // marker updates the flight task rejected
  std::optional<Vec3> referencing_error_m;  // the object's geo-referencing error r(est) - r(true), J (if requested)
};

// One variant of one tracker count: the truth and every method's outcome.
struct VariantOutcome {
  int n_st{1};
  std::uint64_t variant{0};
  Vec3 theta_true_arcsec{Vec3::Zero()};
  std::vector<MethodOutcome> methods;       // in the order of ExperimentResult::methods
  std::optional<Vec3> bound_sigma_arcsec;   // the root of the bound's variances, if the experiment has a bound
};

struct ExperimentResult {
  std::string scenario;
  std::vector<TableRow> calibration;   // arcsec
  std::vector<TableRow> referencing;   // metres (if requested)
  double wall_s{0.0};
  std::vector<std::string> methods;      // the names of VariantOutcome::methods
  std::vector<VariantOutcome> variants;  // by tracker count, then variant number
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
// `calibration` holds the rows, `variants` each filter variant's outcome (sigma from P).
ExperimentResult run_observer_ablation(const sim::ScenarioConfig& cfg, const ExperimentOptions& opt);

}  // namespace calib::ground
