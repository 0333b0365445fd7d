#pragma once
// Where an output came from. Every JSON report, summary and CSV file that
// calib-ground writes (paper, montecarlo, convergence, monitor) carries the
// same record: the program, its version and git state (calib/common/build_info.hpp),
// its command line, the scenario it ran (the file and the SHA-256 of the file's
// bytes, calib/sim/digest.hpp), when the program started (UTC, ISO-8601) and
// the wall-clock seconds from then to the write of the record. In JSON it is
// the object "provenance"; in CSV the lines "# key: value" before the header
// (docs/analysis.md: every reader skips lines that start with '#').
#include <chrono>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "calib/sim/config.hpp"

namespace calib::ground {

// The command line and the start time, once, first thing in main. Without it
// (a test calling a writer directly) the record has an empty command line and
// the time of the first record as its start.
void record_invocation(int argc, const char* const* argv);

struct Provenance {
  std::string program;          // argv[0]'s file name
  std::string version;          // project(VERSION)
  std::string git_describe;     // `git describe --tags --always --dirty` at build time
  std::string git_hash;         // full commit hash at build time
  std::string command_line;     // argv, each argument quoted for a POSIX shell where it needs it
  std::string scenario_file;    // empty if this program did not read it (the monitor: the sim did)
  std::string scenario_sha256;  // hex; empty if not known (yet)
  std::string started_utc;      // e.g. 2025-03-01T12:34:56.789Z
  double wall_s{0.0};           // from the start to this record
};

// The record now, for a scenario source (sim::ScenarioConfig::source).
Provenance provenance(const sim::ScenarioSource& scenario);

nlohmann::json to_json(const Provenance& p);

// Extra "# key: value" lines a file adds after the record (e.g. its seed).
using CsvNotes = std::vector<std::pair<std::string, std::string>>;

// The record as CSV comment lines, "# key: value\n" each, then the notes.
std::string csv_comments(const Provenance& p, const CsvNotes& notes = {});

// One argument as a POSIX shell reads it back: as is if it has only safe
// characters, in single quotes otherwise, $'...' if it has control characters
// (so that a command line is always one line).
std::string shell_quoted(const std::string& arg);

// ISO-8601 UTC with milliseconds, "YYYY-MM-DDThh:mm:ss.sssZ".
std::string iso8601_utc(std::chrono::system_clock::time_point t);

}  // namespace calib::ground
