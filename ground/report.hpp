#pragma once
// Printing and JSON of experiment tables.
#include <iosfwd>
#include <string>
#include <vector>

#include "calib/ground/experiment.hpp"
#include "calib/ground/provenance.hpp"

namespace calib::ground {

// One output convention for every subcommand: --out DIR (made if missing) with
// these fixed names inside (the monitor adds its logs, docs/analysis.md).
inline constexpr const char* kSummaryJson = "summary.json";
inline constexpr const char* kVariantsCsv = "variants.csv";
inline constexpr const char* kConvergenceCsv = "convergence.csv";
inline constexpr const char* kConvergencePng = "convergence.png";
inline constexpr const char* kTrackCsv = "track.csv";  // theta_hat(t) against a moving truth (write_track_csv)
inline constexpr const char* kTrackPng = "track.png";

// Our rows side by side with the paper's (same columns as the paper).
void print_table(std::ostream& os, int table, const std::string& title, const std::vector<TableRow>& rows);

// {"table": N, "scenario": ..., "runs": ..., "seed": ..., "rows": [{"method", "n_st", "mean", "std", "units", "n"}],
//  "provenance": {...}} (calib/ground/provenance.hpp)
void write_json(const std::string& path, int table, const std::string& scenario, int runs, std::uint64_t seed,
                const std::vector<TableRow>& rows, const Provenance& provenance);

// The per-variant CSV (variants.csv, docs/analysis.md): `comments` (the
// provenance, csv_comments), a header, then one row per tracker count and
// variant: n_st, variant, theta{1,2,3}_true_arcsec, then per method <m> (in
// r.methods' order) <m>_err{1,2,3}_arcsec (rot_log(C_true C_est^T)),
// <m>_sigma{1,2,3}_arcsec (from the covariance it claims), <m>_converged (0/1),
// <m>_iterations, <m>_rejected (marker updates), and <m>_ref_err_{x,y,z}_m if
// the object was geo-referenced; then bound_sigma{1,2,3}_arcsec if the
// experiment has a bound. A field a method does not report is empty. Numbers
// as %.17g (they read back exactly).
void write_variants_csv(const std::string& path, const ExperimentResult& r, const std::string& comments);

// Where paper and montecarlo write their results.
struct OutputOptions {
  std::string dir;   // --out DIR: DIR/summary.json (the rows) and DIR/variants.csv; empty: none
  std::string json;  // --json FILE (the former spelling): the rows alone; empty: none
};

// The rows of a table (write_json) and every variant of `r` (write_variants_csv,
// with the seed and run count in its notes), as `out` asks; each with the
// provenance of `scenario`. Returns the files written.
std::vector<std::string> write_outputs(const OutputOptions& out, int table, const ExperimentResult& r,
                                       const std::vector<TableRow>& rows, const ExperimentOptions& opt,
                                       const sim::ScenarioSource& scenario);

}  // namespace calib::ground
