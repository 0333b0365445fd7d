#include "calib/ground/fault_campaign.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "calib/core/scoring.hpp"
#include "calib/ground/monte_carlo.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/ground/provenance.hpp"
#include "calib/sim/cli_checks.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

namespace calib::ground {

using sim::FaultConfig;
using sim::FaultKind;

double chi_square_quantile(double p, double dof) {
  // Acklam's rational approximation of the standard normal quantile (relative error < 1.2e-9).
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                                 1.383577518672690e+02, -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                                 6.680131188771972e+01, -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                                 -2.549732539343734e+00, 4.374664141464968e+00, 2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                                 3.754408661907416e+00};
  if (!(p > 0.0 && p < 1.0) || !(dof > 0.0)) throw std::invalid_argument("chi_square_quantile: p in (0, 1), dof > 0");
  const double q = std::min(p, 1.0 - p);
  const double r = std::sqrt(-2.0 * std::log(q));
  double z = 0.0;
  if (q < 0.02425) {
    z = (((((c[0] * r + c[1]) * r + c[2]) * r + c[3]) * r + c[4]) * r + c[5]) /
        ((((d[0] * r + d[1]) * r + d[2]) * r + d[3]) * r + 1.0);
  } else {
    const double u = q - 0.5, s = u * u;
    z = -(((((a[0] * s + a[1]) * s + a[2]) * s + a[3]) * s + a[4]) * s + a[5]) * u /
        (((((b[0] * s + b[1]) * s + b[2]) * s + b[3]) * s + b[4]) * s + 1.0);
  }
  if (p < 0.5) z = -z;
  // Wilson-Hilferty: (X/k)^(1/3) is nearly normal with mean 1 - 2/(9k), variance 2/(9k).
  const double v = 2.0 / (9.0 * dof);
  const double w = 1.0 - v + z * std::sqrt(v);
  return dof * w * w * w;
}

std::array<double, 2> mean_nees_band(int runs) {
  const double n = static_cast<double>(runs);
  return {chi_square_quantile(0.025, 3.0 * n) / n, chi_square_quantile(0.975, 3.0 * n) / n};
}

namespace {

// What turns each kind on; its other keys (sizes, lengths) are inert without it.
struct KindSwitch {
  FaultKind kind;
  double FaultConfig::*on;
};
constexpr KindSwitch kSwitches[] = {
    {FaultKind::kCentroidOutlier, &FaultConfig::centroid_outlier_fraction},
    {FaultKind::kMisidentified, &FaultConfig::misidentified_fraction},
    {FaultKind::kTrackerDropout, &FaultConfig::tracker_dropout_fraction},
    {FaultKind::kTrackerStuck, &FaultConfig::tracker_stuck_fraction},
    {FaultKind::kGpsOutage, &FaultConfig::gps_outage_fraction},
    {FaultKind::kGpsJump, &FaultConfig::gps_jump_fraction},
    {FaultKind::kDuplicate, &FaultConfig::duplicate_fraction},
    {FaultKind::kReorder, &FaultConfig::reorder_fraction},
    {FaultKind::kLate, &FaultConfig::late_fraction},
    {FaultKind::kJitter, &FaultConfig::timestamp_jitter_s},
    {FaultKind::kNan, &FaultConfig::nan_fraction},
};
static_assert(std::size(kSwitches) == static_cast<std::size_t>(sim::kFaultKindCount));

FaultConfig only(const FaultConfig& f, std::initializer_list<FaultKind> kinds) {
  FaultConfig g = f;
  for (const KindSwitch& s : kSwitches) {
    if (std::find(kinds.begin(), kinds.end(), s.kind) == kinds.end()) g.*s.on = 0.0;
  }
  return g;
}

bool enabled(const FaultConfig& f, FaultKind k) {
  return f.*kSwitches[static_cast<std::size_t>(k)].on > 0.0;
}

// One replay's contribution to a row.
struct RunOutcome {
  std::array<std::uint64_t, sim::kFaultKindCount> injected{};
  std::array<std::uint64_t, sim::kFaultKindCount> events{};
  std::array<std::array<std::uint64_t, kTaskRejectReasonCount>, kInputCount> rejected{};
  std::array<std::uint64_t, kStatusCount> core_rejected{};
  std::uint64_t applied{0};
  std::uint64_t gated_runs{0};
  std::uint64_t recoveries{0};
  std::uint64_t readmitted{0};
  Vec3 sigma_arcsec{Vec3::Zero()};
  Vec3 error_rad{Vec3::Zero()};
  double nees{0.0};
};

RunOutcome replay(const sim::VariantData& v, const TaskConfig& config, const sim::FaultLog& log) {
  const ReplayResult r = replay_task(v, config);
  RunOutcome o;
  for (int k = 0; k < sim::kFaultKindCount; ++k) {
    o.injected[static_cast<std::size_t>(k)] = log.count(static_cast<FaultKind>(k));
    o.events[static_cast<std::size_t>(k)] = log.events[static_cast<std::size_t>(k)];
  }
  for_each_input([&]<class S>(std::type_identity<S>) {
    const InputCounters& c = InputTraits<S>::counters(r.health);
    std::copy(c.rejected.begin(), c.rejected.end(), o.rejected[kInputIndex<S>].begin());
  });
  std::copy(r.health.core_rejected.begin(), r.health.core_rejected.end(), o.core_rejected.begin());
  o.applied = r.health.centroids_applied;
  o.gated_runs = r.health.gated_runs;
  o.recoveries = r.health.recoveries;
  o.readmitted = r.health.recovery_readmitted;
  o.sigma_arcsec = sigma_arcsec(r.estimate.P);
  o.error_rad = calibration_residual(v.truth.C_EK, r.estimate.C_EK);
  o.nees = o.error_rad.dot(r.estimate.P.ldlt().solve(o.error_rad));
  return o;
}

CampaignRowResult total(const std::string& name, const FaultConfig& f, const std::vector<RunOutcome>& runs) {
  CampaignRowResult t;
  t.name = name;
  t.faults = f;
  Vec3 e2 = Vec3::Zero();
  for (const RunOutcome& o : runs) {
    for (std::size_t k = 0; k < o.injected.size(); ++k) {
      t.injected[k] += o.injected[k];
      t.events[k] += o.events[k];
    }
    for (std::size_t i = 0; i < o.rejected.size(); ++i) {
      for (std::size_t j = 0; j < o.rejected[i].size(); ++j) t.rejected[i][j] += o.rejected[i][j];
    }
    for (std::size_t j = 0; j < o.core_rejected.size(); ++j) t.core_rejected[j] += o.core_rejected[j];
    t.applied += o.applied;
    t.gated_runs += o.gated_runs;
    t.recoveries += o.recoveries;
    t.readmitted += o.readmitted;
    t.sigma_arcsec += o.sigma_arcsec;
    e2 += o.error_rad.cwiseAbs2();
    t.mean_nees += o.nees;
    if (o.nees > kNeesOutlier) ++t.runs_inconsistent;
  }
  const double n = static_cast<double>(runs.size());
  t.sigma_arcsec /= n;
  t.error_rms_arcsec = (e2 / n).cwiseSqrt() * kArcsecPerRad;
  t.mean_nees /= n;
  return t;
}

}  // namespace

std::vector<CampaignRow> campaign_rows(const FaultConfig& f) {
  std::vector<CampaignRow> rows;
  for (const KindSwitch& s : kSwitches) {
    if (enabled(f, s.kind)) rows.push_back({sim::to_string(s.kind), only(f, {s.kind})});
  }
  const std::size_t kinds = rows.size();
  const bool goal = enabled(f, FaultKind::kCentroidOutlier) && enabled(f, FaultKind::kMisidentified);
  if (goal) rows.push_back({"goal", only(f, {FaultKind::kCentroidOutlier, FaultKind::kMisidentified})});
  if (kinds > (goal ? 2u : 1u)) rows.push_back({"all", f});
  return rows;
}

FaultCampaignResult run_fault_campaign(const sim::ScenarioConfig& cfg, const FaultCampaignOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<CampaignRow> rows = campaign_rows(cfg.faults);
  if (rows.empty()) throw std::invalid_argument("scenario " + cfg.name + ": its [faults] section enables no fault");
  FaultCampaignResult result;
  result.scenario = cfg.name;
  result.runs = opt.runs;
  result.seed = opt.seed.value_or(cfg.seed);
  result.nees_band = mean_nees_band(opt.runs);
  const sim::Simulator simulator(cfg);
  const SensorNoise noise = sensor_noise(cfg);
  const auto one_variant = [&](std::uint64_t k) {
    const sim::VariantData v = simulator.run_variant(result.seed, k);
    const TaskConfig config = task_config_for(v, make_onboard_config(noise, v.camera_model, v.C_EK_model), noise);
    std::vector<RunOutcome> out{replay(v, config, {})};
    for (const CampaignRow& row : rows) {
      sim::ScenarioConfig faulted = cfg;
      faulted.faults = row.faults;
      sim::VariantData fv = v;
      const sim::FaultLog log = sim::apply_faults(faulted, fv);
      out.push_back(replay(fv, config, log));
    }
    return out;
  };
  const auto outcomes =
      run_monte_carlo(opt.runs, opt.threads, one_variant, ProgressOptions{opt.progress, "fault campaign " + cfg.name});
  const auto row_of = [&](std::size_t i) {
    std::vector<RunOutcome> runs;
    for (const auto& o : outcomes) runs.push_back(o[i]);
    return runs;
  };
  result.clean = total("clean", FaultConfig{}, row_of(0));
  for (std::size_t i = 0; i < rows.size(); ++i) result.rows.push_back(total(rows[i].name, rows[i].faults, row_of(i + 1)));
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

bool meets_goal(const CampaignRowResult& row, const FaultCampaignResult& r) {
  const bool sigma_ok = (row.sigma_arcsec.array() <= 1.10 * r.clean.sigma_arcsec.array()).all();
  return sigma_ok && row.mean_nees >= r.nees_band[0] && row.mean_nees <= r.nees_band[1];
}

namespace {

template <class T>
const char* input_name() {
  return InputTraits<T>::name;
}
const char* input_name(int i) {
  const char* name = "";
  for_each_input([&]<class S>(std::type_identity<S>) {
    if (kInputIndex<S> == i) name = input_name<S>();
  });
  return name;
}

nlohmann::json vec_json(const Vec3& v) { return {v(0), v(1), v(2)}; }

nlohmann::json row_json(const CampaignRowResult& t) {
  nlohmann::json injected = nlohmann::json::object(), events = nlohmann::json::object();
  for (int k = 0; k < sim::kFaultKindCount; ++k) {
    const auto i = static_cast<std::size_t>(k);
    if (t.injected[i] > 0) injected[sim::to_string(static_cast<FaultKind>(k))] = t.injected[i];
    if (t.events[i] > 0) events[sim::to_string(static_cast<FaultKind>(k))] = t.events[i];
  }
  nlohmann::json rejected = nlohmann::json::object();
  for (int i = 0; i < kInputCount; ++i) {
    nlohmann::json by_reason = nlohmann::json::object();
    for (int j = 0; j < kTaskRejectReasonCount; ++j) {
      const std::uint64_t n = t.rejected[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      if (n > 0) by_reason[to_string(static_cast<TaskRejectReason>(j))] = n;
    }
    rejected[input_name(i)] = by_reason;
  }
  nlohmann::json core = nlohmann::json::object();
  for (int j = 0; j < kStatusCount; ++j) {
    if (t.core_rejected[static_cast<std::size_t>(j)] > 0) {
      core[to_string(static_cast<Status>(j))] = t.core_rejected[static_cast<std::size_t>(j)];
    }
  }
  return {{"name", t.name},           {"injected_samples", injected},     {"injected_images", events},
          {"rejected", rejected},     {"core_rejected", core},            {"gated", t.gated()},
          {"centroids_applied", t.applied},
          {"recovery", {{"started", t.gated_runs}, {"changed_the_estimate", t.recoveries}, {"readmitted", t.readmitted}}},
          {"sigma_arcsec", vec_json(t.sigma_arcsec)},
          {"error_rms_arcsec", vec_json(t.error_rms_arcsec)}, {"mean_nees", t.mean_nees},
          {"runs_nees_above_99_9_percent", t.runs_inconsistent}};
}

std::string fmt(const char* f, double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, x);
  return buf;
}

std::string vec_text(const Vec3& v, const char* f = "%.2f") {
  return fmt(f, v(0)) + " " + fmt(f, v(1)) + " " + fmt(f, v(2));
}

// What was injected, per run.
std::string injected_text(const CampaignRowResult& t, int runs) {
  std::string s;
  for (int k = 0; k < sim::kFaultKindCount; ++k) {
    const auto i = static_cast<std::size_t>(k);
    if (t.injected[i] == 0 && t.events[i] == 0) continue;
    if (!s.empty()) s += "; ";
    s += std::string(sim::to_string(static_cast<FaultKind>(k))) + " " +
         fmt("%.1f", static_cast<double>(t.injected[i]) / runs) + " samples";
    if (t.events[i] > 0) s += " (" + fmt("%.1f", static_cast<double>(t.events[i]) / runs) + " images)";
  }
  return s;
}

// Refusals beyond the clean run's, per run, by input and reason (and the core's by status).
std::string refused_text(const CampaignRowResult& t, const CampaignRowResult& clean, int runs) {
  std::string s;
  const auto add = [&](const std::string& what, std::uint64_t n, std::uint64_t n0) {
    if (n == n0) return;
    if (!s.empty()) s += ", ";
    s += what + " " + fmt("%+.1f", (static_cast<double>(n) - static_cast<double>(n0)) / runs);
  };
  for (int i = 0; i < kInputCount; ++i) {
    for (int j = 0; j < kTaskRejectReasonCount; ++j) {
      const auto a = static_cast<std::size_t>(i), b = static_cast<std::size_t>(j);
      add(std::string(input_name(i)) + "." + to_string(static_cast<TaskRejectReason>(j)), t.rejected[a][b],
          clean.rejected[a][b]);
    }
  }
  for (int j = 0; j < kStatusCount; ++j) {
    const auto b = static_cast<std::size_t>(j);
    add(std::string("of which ") + to_string(static_cast<Status>(j)), t.core_rejected[b], clean.core_rejected[b]);
  }
  // The task's recovery (TaskConfig::recovery), rare: totals over the runs, not per run.
  if (t.gated_runs != clean.gated_runs || t.recoveries != clean.recoveries || t.readmitted != clean.readmitted) {
    if (!s.empty()) s += "; ";
    s += "recoveries in all runs: " + std::to_string(t.gated_runs) + " started, " + std::to_string(t.recoveries) +
         " changed the estimate, " + std::to_string(t.readmitted) + " gated markers readmitted";
  }
  return s.empty() ? "none" : s;
}

}  // namespace

nlohmann::json to_json(const FaultCampaignResult& r) {
  nlohmann::json rows = nlohmann::json::array();
  for (const CampaignRowResult& t : r.rows) {
    nlohmann::json j = row_json(t);
    j["sigma_ratio"] = vec_json(t.sigma_arcsec.cwiseQuotient(r.clean.sigma_arcsec));
    j["meets_goal"] = meets_goal(t, r);
    rows.push_back(j);
  }
  return {{"scenario", r.scenario}, {"runs", r.runs},          {"seed", r.seed},
          {"nees_band_95", {r.nees_band[0], r.nees_band[1]}},  {"clean", row_json(r.clean)},
          {"rows", rows},           {"wall_s", r.wall_s}};
}

void print_fault_campaign(std::ostream& os, const FaultCampaignResult& r) {
  const int n = r.runs;
  os << "Fault campaign, scenario " << r.scenario << ", " << n << " variants, seed " << r.seed << ", "
     << fmt("%.1f", r.wall_s) << " s. Counts per run; refusals beyond the clean run's; sigma = mean sqrt(diag P); "
     << "mean NEES 95 % band " << fmt("%.2f", r.nees_band[0]) << ".." << fmt("%.2f", r.nees_band[1]) << "\n\n";
  os << "| fault | injected per run | refused per run, beyond the clean run | sigma / clean (x y z) | error RMS, "
        "arcsec (x y z) | mean NEES | runs NEES > 16.3 |\n|---|---|---|---|---|---|---|\n";
  os << "| clean | - | centroids applied " << fmt("%.1f", static_cast<double>(r.clean.applied) / n) << ", sigma "
     << vec_text(r.clean.sigma_arcsec) << " arcsec | 1 1 1 | " << vec_text(r.clean.error_rms_arcsec) << " | "
     << fmt("%.2f", r.clean.mean_nees) << " | " << r.clean.runs_inconsistent << " |\n";
  for (const CampaignRowResult& t : r.rows) {
    os << "| " << t.name << " | " << injected_text(t, n) << " | " << refused_text(t, r.clean, n) << " | "
       << vec_text(t.sigma_arcsec.cwiseQuotient(r.clean.sigma_arcsec), "%.3f") << " | "
       << vec_text(t.error_rms_arcsec) << " | " << fmt("%.2f", t.mean_nees) << " | " << t.runs_inconsistent
       << " |\n";
  }
  for (const CampaignRowResult& t : r.rows) {
    if (t.name == "goal") os << "\ngoal (sigma within 10 % of the clean run, NEES in its band): "
                             << (meets_goal(t, r) ? "met" : "NOT met") << "\n";
  }
}

FaultCampaignCommand::FaultCampaignCommand(CLI::App& app) {
  sub_ = app.add_subcommand("faults", "Fault campaign: the flight task on N variants, clean and with each fault of "
                                      "the scenario's [faults] section (docs/reliability.md)");
  sub_->add_option("--scenario", scenario_, "Scenario TOML file with a [faults] section")
      ->required()
      ->check(CLI::ExistingFile);
  sub_->add_option("--runs", opt_.runs, "Variants per row")->check(CLI::Range(2, 100000))->capture_default_str();
  seed_option_ = sub_->add_option("--seed", seed_, "Random seed (default: the scenario's)")->check(sim::unsigned_decimal());
  sub_->add_option("--threads", opt_.threads, "Worker threads (0: all cores)")->check(CLI::Range(0, 256))->capture_default_str();
  start_option_ = sub_->add_option("--start-s", start_s_,
                                   "Inject no fault before this sim-clock time, s (default: the scenario's faults.start_s)")
                      ->check(sim::finite_in(0.0, 1e9));
  sub_->add_option("--out", out_, "Output directory (made if missing): faults.json; default: none");
}

int FaultCampaignCommand::run() {
  sim::ScenarioConfig cfg = sim::load_scenario(scenario_);
  if (*seed_option_) opt_.seed = seed_;
  if (*start_option_) {
    cfg.faults.start_s = start_s_;
    cfg.faults.validate();
  }
  const FaultCampaignResult r = run_fault_campaign(cfg, opt_);
  print_fault_campaign(std::cout, r);
  if (!out_.empty()) {
    std::filesystem::create_directories(out_);
    const std::string file = (std::filesystem::path(out_) / "faults.json").string();
    nlohmann::json j = to_json(r);
    j["provenance"] = ground::to_json(provenance(cfg.source));
    std::ofstream(file) << j.dump(2) << "\n";
    std::printf("wrote %s\n", file.c_str());
  }
  return 0;
}

}  // namespace calib::ground
