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

}  // namespace calib::ground
