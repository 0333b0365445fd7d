#pragma once
// Fault campaigns (docs/reliability.md "Fault campaigns"): the flight task
// replayed in-process (replay_task) on N variants of a scenario, clean and
// with each fault of the scenario's [faults] section alone (sim/faults.hpp),
// then the goal's combination (centroid outliers + misidentified markers) and
// every fault at once. Faulted and clean runs share their variants: the same
// seeds, the same sensor noise; the faults draw from their own stream.
//
// Per row: what was injected, what the task refused by TaskRejectReason (and
// how many centroids the innovation gate refused), the onboard sigma (mean
// over runs of sqrt(diag P)) against the clean run's, the error RMS and the
// mean NEES of theta (e' P^-1 e, 3 dof) with its 95 % band for N runs.
#include <CLI/CLI.hpp>
#include <array>
#include <cstdint>
#include <iosfwd>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/core/status.hpp"
#include "calib/core/types.hpp"
#include "calib/sim/config.hpp"
#include "calib/sim/faults.hpp"
#include "calib/task/input_channels.hpp"
#include "calib/task/task_status.hpp"

namespace calib::ground {

// Quantile p of the chi-square distribution with `dof` degrees of freedom,
// by the Wilson-Hilferty cube-root normal approximation (relative error below
// 1e-3 for dof >= 30, the band of 10 or more runs).
double chi_square_quantile(double p, double dof);

// The 99.9 % quantile of chi-square with 3 dof: a run above it is counted as
// inconsistent (one in a thousand of a consistent filter's runs).
inline constexpr double kNeesOutlier = 16.266;

// The 95 % band of the mean NEES of `runs` runs of a 3-dof state: chi2(3N)/N at 2.5 % and 97.5 %.
std::array<double, 2> mean_nees_band(int runs);

struct CampaignRow {
  std::string name;       // the fault kind, "goal" or "all"
  sim::FaultConfig faults;
};

// One row per fault kind `f` enables (that kind's keys only, the others off);
// "goal" (centroid outliers + misidentified markers) when both are on; "all"
// when other kinds are on too.
std::vector<CampaignRow> campaign_rows(const sim::FaultConfig& f);

// Totals over the runs of one row.
struct CampaignRowResult {
  std::string name;
  sim::FaultConfig faults;
  std::array<std::uint64_t, sim::kFaultKindCount> injected{};  // samples (records) by kind
  std::array<std::uint64_t, sim::kFaultKindCount> events{};    // images hit (dropout, stuck, outage)
  std::array<std::array<std::uint64_t, kTaskRejectReasonCount>, kInputCount> rejected{};  // by input, reason
  std::array<std::uint64_t, kStatusCount> core_rejected{};     // centroids, by calib::Status
  std::uint64_t applied{0};                                    // centroids the calibrator took
  std::uint64_t gated_runs{0};   // the task's recovery (TaskHealth): started,
  std::uint64_t recoveries{0};   // of which changed the estimate,
  std::uint64_t readmitted{0};   // gated markers it applied
  Vec3 sigma_arcsec{Vec3::Zero()};     // mean over runs of sqrt(diag P)
  Vec3 error_rms_arcsec{Vec3::Zero()};
  double mean_nees{0.0};
  int runs_inconsistent{0};            // runs whose NEES exceeds kNeesOutlier
  [[nodiscard]] std::uint64_t gated() const { return core_rejected[static_cast<int>(Status::kInnovationGate)]; }
};

struct FaultCampaignOptions {
  int runs{50};
  std::optional<std::uint64_t> seed;  // default: the scenario's
  int threads{0};
  bool progress{true};
};

struct FaultCampaignResult {
  std::string scenario;
  int runs{0};
  std::uint64_t seed{0};
  CampaignRowResult clean;
  std::vector<CampaignRowResult> rows;
  std::array<double, 2> nees_band{};
  double wall_s{0.0};
};

// Throws std::invalid_argument when cfg.faults enables nothing.
FaultCampaignResult run_fault_campaign(const sim::ScenarioConfig& cfg, const FaultCampaignOptions& opt);

// The goal (docs/reliability.md): sigma within 10 % of the clean run's on every axis, NEES in its band.
bool meets_goal(const CampaignRowResult& row, const FaultCampaignResult& r);

nlohmann::json to_json(const FaultCampaignResult& r);
void print_fault_campaign(std::ostream& os, const FaultCampaignResult& r);

// `calib-ground faults`: registers the subcommand on the ground tool's app (ground/main.cpp).
class FaultCampaignCommand {
 public:
  explicit FaultCampaignCommand(CLI::App& app);
  [[nodiscard]] bool parsed() const { return sub_ != nullptr && sub_->parsed(); }
  int run();

 private:
  CLI::App* sub_{nullptr};
  std::string scenario_;
  std::string out_;
  FaultCampaignOptions opt_;
  std::uint64_t seed_{0};
  CLI::Option* seed_option_{nullptr};
  double start_s_{0.0};
  CLI::Option* start_option_{nullptr};
};

}  // namespace calib::ground
