// calib-ground: the ground tool. Subcommands:
//   paper        --table 1|2|3|4|5   the paper's tables, ours next to theirs
//   montecarlo   --scenario FILE     any scenario, every estimator (--ablation: the onboard filter's ingredients)
//   convergence  one variant's onboard convergence, plotted with +-3 sigma from P
//   monitor      the DDS monitor/logger of the SIL rig (ground/dds)
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <iostream>

#include "calib/core/rotations.hpp"
#include "calib/ground/experiment.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/ground/plot.hpp"
#include "calib/ground/report.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/ground/unknown_experiment.hpp"
#include "calib/sim/simulator.hpp"
#include "calib/sim/scenario.hpp"
#ifdef CALIB_HAVE_MONITOR
#include "calib/ground/dds/monitor_command.hpp"
#endif

#ifndef CALIB_SCENARIO_DIR
#define CALIB_SCENARIO_DIR "sim/scenarios"
#endif

using namespace calib;
using namespace calib::ground;

namespace {

std::string title_for(int table, const ExperimentResult& r, const ExperimentOptions& o) {
  const char* what = table == 1   ? "Table 1 - unknown markers, three areas"
                     : table == 2 ? "Table 2 - referencing object No 7 of area B after Table 1's calibration"
                     : table == 3 ? "Table 3 - known markers, theta ~ N(0, 10')"
                     : table == 4 ? "Table 4 - referencing object No 7 of area B after Table 3's calibration"
                     : table == 5 ? "Table 5 - known markers, theta ~ N(0, 1 deg)"
                                  : "Monte Carlo";
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s. scenario %s, %d variants, seed %llu, %.1f s. %s", what, r.scenario.c_str(),
                o.runs, static_cast<unsigned long long>(o.seed), r.wall_s,
                (table == 2 || table == 4) ? "metres" : "arcsec");
  return buf;
}

int run_experiment(int table, const sim::ScenarioConfig& cfg, ExperimentOptions opt, const std::string& json) {
  opt.referencing = table == 4;
  const ExperimentResult r = run_known_marker_experiment(cfg, opt);
  const auto& rows = table == 4 ? r.referencing : r.calibration;
  print_table(std::cout, table, title_for(table, r, opt), rows);
  if (!json.empty()) write_json(json, table, r.scenario, opt.runs, opt.seed, rows);
  return 0;
}

// Every marker of every area used for calibration instead of the scenario's list.
void use_all_markers(sim::ScenarioConfig& cfg) {
  cfg.markers.for_calibration.clear();
  for (int k = 1; k <= cfg.markers.grid_size * cfg.markers.grid_size; ++k) cfg.markers.for_calibration.push_back(k);
  cfg.name += "+all_markers";
}

// Unknown markers (Tables 1, 2): lsq_once, paper_observer, bundle_adjustment, bound.
int run_unknown_experiment(int table, sim::ScenarioConfig cfg, ExperimentOptions opt, const std::string& json) {
  opt.referencing = opt.referencing || table == 2;
  const UnknownExperimentResult r = run_unknown_marker_experiment(cfg, opt);
  const bool ref = table == 2;
  const auto& rows = ref ? r.table.referencing : r.table.calibration;
  print_table(std::cout, table, title_for(table, r.table, opt), rows);
  for (std::size_t i = 0; i < r.ba_converged.size(); ++i) {
    std::printf("bundle_adjustment N_ST=%d: converged %d/%d, covariance %d/%d, %.1f iterations on average\n",
                opt.n_st[i], r.ba_converged[i], opt.runs, r.ba_covariance_ok[i], opt.runs,
                r.ba_mean_iterations[i]);
  }
  if (!ref && table != 0) {
    // The target: bundle_adjustment std within 15 % of the bound on each axis.
    for (const int n : opt.n_st) {
      const TableRow* ba = nullptr;
      const TableRow* bound = nullptr;
      for (const auto& row : r.table.calibration) {
        if (row.n_st != n) continue;
        if (row.method == "bundle_adjustment") ba = &row;
        if (row.method == "bound") bound = &row;
      }
      if (!ba || !bound) continue;
      const Vec3 q = ba->std.cwiseQuotient(bound->std);
      const bool met = ((q.array() - 1.0).abs() <= 0.15).all();
      std::printf("bundle_adjustment std / bound N_ST=%d: %.3f %.3f %.3f (target: within 15 %% on each axis: %s)\n", n,
                  q(0), q(1), q(2), met ? "met" : "NOT met");
    }
  }
  if (opt.referencing) {
    if (table == 0) print_table(std::cout, 2, "Geo-referencing of the object, metres", r.table.referencing);
    print_area_markers(std::cout,
                       "Every marker of the referencing area, pooled over markers and variants, metres "
                       "(bound: predicted rms)",
                       r);
  }
  if (!json.empty()) write_json(json, table, r.table.scenario, opt.runs, opt.seed, rows);
  return 0;
}

// One variant through the onboard filter, its convergence plotted.
int run_convergence(sim::ScenarioConfig cfg, std::uint64_t seed, std::uint64_t variant, int n_st,
                    const std::string& out) {
  cfg.star_tracker.count = n_st;
  const sim::Simulator simulator(cfg);
  const sim::VariantData v = simulator.run_variant(seed, variant);
  const OnboardConfig onboard = make_onboard_config(sensor_noise(cfg), v.camera_model, v.C_EK_model);
  const ReplayResult r = replay_task(v, task_config_for(v, onboard), true);
  std::vector<ConvergencePoint> points;
  for (const auto& e : r.history) {
    points.push_back(ConvergencePoint{e.t_s, static_cast<int>(e.accepted),
                                      rotation_difference(v.truth.C_EK, e.C_EK) * kArcsecPerRad,
                                      e.P.diagonal().cwiseSqrt() * kArcsecPerRad});
  }
  const std::string title = "onboard filter, scenario " + cfg.name + ", N_ST " + std::to_string(n_st) +
                            ", seed " + std::to_string(seed) + ", variant " + std::to_string(variant);
  write_convergence_plot(points, title, out + ".csv", out + ".png");
  const auto& last = points.back();
  std::printf("%s: %zu estimates; final error %.2f %.2f %.2f arcsec, sigma %.2f %.2f %.2f arcsec\nwrote %s.csv %s.png\n",
              title.c_str(), points.size(), last.error_arcsec(0), last.error_arcsec(1), last.error_arcsec(2),
              last.sigma_arcsec(0), last.sigma_arcsec(1), last.sigma_arcsec(2), out.c_str(), out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Ground tool of the camera / star-tracker calibration"};
  app.require_subcommand(1);

  ExperimentOptions opt;
  std::string json;
  int table = 3;
  std::string scenario;
  std::vector<int> n_st;
  bool ablation = false;

  auto* paper = app.add_subcommand("paper", "Reproduce one of the paper's tables (ours next to theirs)");
  paper->add_option("--table", table, "Table number")->required()->check(CLI::IsMember({1, 2, 3, 4, 5}));
  // --runs and --seed default to the scenario file's `runs` and `seed`.
  CLI::Option* paper_runs =
      paper->add_option("--runs", opt.runs, "Monte Carlo variants per tracker count (default: the scenario's)")
          ->check(CLI::Range(2, 100000));
  CLI::Option* paper_seed = paper->add_option("--seed", opt.seed, "Random seed (default: the scenario's)");
  paper->add_option("--threads", opt.threads, "Worker threads (0: all cores)")->check(CLI::Range(0, 256));
  paper->add_option("--json", json, "Write the rows as JSON to this file");
  std::string markers = "calibration";
  paper->add_option("--markers", markers, "Tables 1, 2: markers used, 'calibration' (the scenario's, 1 and 16) or 'all'")
      ->check(CLI::IsMember({"calibration", "all"}));

  auto* mc = app.add_subcommand("montecarlo", "Monte Carlo of any scenario file with every estimator");
  mc->add_option("--scenario", scenario, "Scenario TOML file")->required()->check(CLI::ExistingFile);
  CLI::Option* mc_runs =
      mc->add_option("--runs", opt.runs, "Monte Carlo variants per tracker count (default: the scenario's)")
          ->check(CLI::Range(2, 100000));
  CLI::Option* mc_seed = mc->add_option("--seed", opt.seed, "Random seed (default: the scenario's)");
  mc->add_option("--threads", opt.threads, "Worker threads (0: all cores)")->check(CLI::Range(0, 256));
  mc->add_option("--n-st", n_st, "Tracker counts to run (default: 1 3)");
  mc->add_flag("--referencing", opt.referencing, "Also geo-reference the scenario's object");
  mc->add_option("--json", json, "Write the rows as JSON to this file");
  mc->add_flag("--ablation", ablation, "Instead: the onboard filter's ingredients one by one (docs/onboard_filter.md)");
  mc->add_option("--markers", markers, "Unknown-marker scenarios: 'calibration' (the scenario's) or 'all'")
      ->check(CLI::IsMember({"calibration", "all"}));

  std::uint64_t variant = 0;
  int conv_n_st = 1;
  std::string out = "convergence";
  std::string conv_scenario = std::string(CALIB_SCENARIO_DIR) + "/table3.toml";
  auto* conv = app.add_subcommand("convergence", "Plot one variant's onboard convergence with +-3 sigma from P");
  conv->add_option("--scenario", conv_scenario, "Scenario TOML file")->check(CLI::ExistingFile);
  CLI::Option* conv_seed = conv->add_option("--seed", opt.seed, "Random seed (default: the scenario's)");
  conv->add_option("--variant", variant, "Variant number");
  conv->add_option("--n-st", conv_n_st, "Number of star trackers")->check(CLI::Range(1, 4));
  conv->add_option("--out", out, "Output prefix: PREFIX.csv and PREFIX.png");

#ifdef CALIB_HAVE_MONITOR
  // calib-ground monitor: subscribes to the calibration topics (ground/dds).
  MonitorCommand monitor(app);
#endif

  CLI11_PARSE(app, argc, argv);
  try {
    if (!n_st.empty()) opt.n_st = n_st;
    // The scenario's own seed and run count unless given on the command line.
    const auto load = [&](const std::string& path, const CLI::Option* seed_opt, const CLI::Option* runs_opt) {
      sim::ScenarioConfig cfg = sim::load_scenario(path);
      if (seed_opt->count() == 0) opt.seed = cfg.seed;
      if (runs_opt != nullptr && runs_opt->count() == 0) opt.runs = cfg.runs;
      return cfg;
    };
    if (*paper) {
      const char* file = table <= 2 ? "/table1.toml" : table == 5 ? "/table5.toml" : "/table3.toml";
      sim::ScenarioConfig cfg = load(std::string(CALIB_SCENARIO_DIR) + file, paper_seed, paper_runs);
      if (table >= 3) return run_experiment(table, cfg, opt, json);
      if (markers == "all") use_all_markers(cfg);
      return run_unknown_experiment(table, cfg, opt, json);
    }
#ifdef CALIB_HAVE_MONITOR
    if (monitor.parsed()) return monitor.run();
#endif
    if (*conv) return run_convergence(load(conv_scenario, conv_seed, nullptr), opt.seed, variant, conv_n_st, out);
    if (*mc) {
      sim::ScenarioConfig cfg = load(scenario, mc_seed, mc_runs);
      if (ablation) {
        const auto rows = run_observer_ablation(cfg, opt);
        print_table(std::cout, 0, "Onboard filter ablation, scenario " + cfg.name + ", " + std::to_string(opt.runs) +
                                      " variants, seed " + std::to_string(opt.seed) + ", arcsec", rows);
        if (!json.empty()) write_json(json, 0, cfg.name, opt.runs, opt.seed, rows);
        return 0;
      }
      if (!cfg.catalogue.enabled) {
        if (markers == "all") use_all_markers(cfg);
        return run_unknown_experiment(0, cfg, opt, json);
      }
      const ExperimentResult r = run_known_marker_experiment(cfg, opt);
      print_table(std::cout, 0, title_for(0, r, opt), r.calibration);
      if (opt.referencing) print_table(std::cout, 0, "Geo-referencing, metres", r.referencing);
      if (!json.empty()) write_json(json, 0, r.scenario, opt.runs, opt.seed, r.calibration);
      return 0;
    }
  } catch (const std::exception& e) {
    std::cerr << "calib-ground: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
