#pragma once
// Printing and JSON of experiment tables.
#include <iosfwd>
#include <string>
#include <vector>

#include "calib/ground/experiment.hpp"
#include "calib/ground/provenance.hpp"

namespace calib::ground {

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

}  // namespace calib::ground
