// calib-ground: the ground tool. Subcommands:
//   paper        --table 1|2|3|4|5   the paper's tables, ours next to theirs
//   montecarlo   --scenario FILE     any scenario, every estimator (--ablation: the onboard filter's ingredients)
//   convergence  one variant's onboard convergence, plotted with +-3 sigma from P
//   export       one simulated variant written as a data set (docs/data-format.md)
//   solve        calibration from a data set: estimates, covariance, chi-square, residuals, outliers
//   faults       fault campaign: each fault of a scenario's [faults] section through the flight task
//   campaign     a moving misalignment tracked over a multi-day campaign, every method against the smoother
//   monitor      the DDS monitor/logger of the SIL rig (ground/dds)
//   record       a rig run recorded from DDS as a data set (ground/dds)
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <stdexcept>

#include "calib/common/build_info.hpp"
#include "calib/sim/cli_checks.hpp"
#include "calib/core/scoring.hpp"
#include "calib/ground/dataset_solve.hpp"
#include "calib/ground/estimators.hpp"
#include "calib/ground/experiment.hpp"
#include "calib/ground/fault_campaign.hpp"
#include "calib/ground/tracking_campaign.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/ground/plot.hpp"
#include "calib/ground/provenance.hpp"
#include "calib/ground/report.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/ground/unknown_experiment.hpp"
#include "calib/sim/dataset.hpp"
#include "calib/sim/faults.hpp"
#include "calib/sim/simulator.hpp"
#include "calib/sim/scenario.hpp"
#ifdef CALIB_HAVE_MONITOR
#include "calib/ground/dds/monitor_command.hpp"
#include "calib/ground/dds/recorder_command.hpp"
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

// The files written, one line.
void print_written(const std::vector<std::string>& files) {
  if (files.empty()) return;
  std::string list;
  for (const auto& f : files) list += " " + f;
  std::printf("wrote%s\n", list.c_str());
}

int run_experiment(int table, const sim::ScenarioConfig& cfg, ExperimentOptions opt, const OutputOptions& out) {
  opt.referencing = table == 4;
  const ExperimentResult r = run_known_marker_experiment(cfg, opt);
  const auto& rows = table == 4 ? r.referencing : r.calibration;
  print_table(std::cout, table, title_for(table, r, opt), rows);
  print_written(write_outputs(out, table, r, rows, opt, cfg.source));
  return 0;
}

// Every marker of every area used for calibration instead of the scenario's list.
void use_all_markers(sim::ScenarioConfig& cfg) {
  cfg.markers.for_calibration.clear();
  for (int k = 1; k <= cfg.markers.grid_size * cfg.markers.grid_size; ++k) cfg.markers.for_calibration.push_back(k);
  cfg.name += "+all_markers";
}

// The target: bundle_adjustment std within 15 % of the bound on each axis.
void print_bound_target(const UnknownExperimentResult& r, const std::vector<int>& n_st) {
  constexpr const char* kTargetMethod = estimator_name(kUnknownMarkerEstimators, "bundle_adjustment");
  for (const int n : n_st) {
    const TableRow* ba = nullptr;
    const TableRow* bound = nullptr;
    for (const auto& row : r.table.calibration) {
      if (row.n_st != n) continue;
      if (row.method == kTargetMethod) ba = &row;
      if (row.method == kBoundRow) bound = &row;
    }
    if (!ba || !bound) continue;
    const Vec3 q = ba->std.cwiseQuotient(bound->std);
    const bool met = ((q.array() - 1.0).abs() <= 0.15).all();
    std::printf("%s std / bound N_ST=%d: %.3f %.3f %.3f (target: within 15 %% on each axis: %s)\n", kTargetMethod, n,
                q(0), q(1), q(2), met ? "met" : "NOT met");
  }
}

// Unknown markers (Tables 1, 2): every estimator of kUnknownMarkerEstimators and the bound.
int run_unknown_experiment(int table, sim::ScenarioConfig cfg, ExperimentOptions opt, const OutputOptions& out) {
  opt.referencing = opt.referencing || table == 2;
  const UnknownExperimentResult r = run_unknown_marker_experiment(cfg, opt);
  const bool ref = table == 2;
  const auto& rows = ref ? r.table.referencing : r.table.calibration;
  print_table(std::cout, table, title_for(table, r.table, opt), rows);
  for (const SolverTally& t : r.solvers) {
    std::printf("%s N_ST=%d: converged %d/%d, covariance %d/%d, %.1f iterations on average\n", t.method.c_str(),
                t.n_st, t.converged, opt.runs, t.covariance_ok, opt.runs, t.mean_iterations);
  }
  if (!ref && table != 0) print_bound_target(r, opt.n_st);
  if (opt.referencing) {
    if (table == 0) print_table(std::cout, 2, "Geo-referencing of the object, metres", r.table.referencing);
    print_area_markers(std::cout,
                       "Every marker of the referencing area, pooled over markers and variants, metres "
                       "(bound: predicted rms)",
                       r);
  }
  print_written(write_outputs(out, table, r.table, rows, opt, cfg.source));
  return 0;
}

// One variant through the onboard filter, its convergence plotted.
int run_convergence(sim::ScenarioConfig cfg, std::uint64_t seed, std::uint64_t variant, int n_st,
                    const std::string& out) {
  cfg.star_tracker.count = n_st;
  const sim::Simulator simulator(cfg);
  sim::VariantData v = simulator.run_variant(seed, variant);
  // The scenario's [faults], if any: the stream calib-sim would play to calib-task.
  const sim::FaultLog faults = sim::apply_faults(cfg, v);
  const SensorNoise noise = sensor_noise(cfg);
  const OnboardConfig onboard = make_onboard_config(noise, v.camera_model, v.C_EK_model);
  const ReplayResult r = replay_task(v, task_config_for(v, onboard, noise), true);
  std::vector<ConvergencePoint> points;
  for (const auto& e : r.history) {
    points.push_back(ConvergencePoint{e.t_s, static_cast<int>(e.accepted),
                                      calibration_residual_arcsec(v.truth.C_EK, e.C_EK), sigma_arcsec(e.P)});
  }
  std::string title = "onboard filter, scenario " + cfg.name + ", N_ST " + std::to_string(n_st) +
                      ", seed " + std::to_string(seed) + ", variant " + std::to_string(variant);
  CsvNotes notes{{"seed", std::to_string(seed)}, {"variant", std::to_string(variant)}, {"n_st", std::to_string(n_st)}};
  if (cfg.faults.any()) {
    title += ", " + std::to_string(faults.records.size()) + " faults injected";
    notes.push_back({"faults_injected", std::to_string(faults.records.size())});
  }
  std::filesystem::create_directories(out);
  const std::string csv = (std::filesystem::path(out) / kConvergenceCsv).string();
  const std::string png = (std::filesystem::path(out) / kConvergencePng).string();
  write_convergence_plot(points, title, csv, png, csv_comments(provenance(cfg.source), notes));
  const auto& last = points.back();
  std::printf("%s: %zu estimates; final error %.2f %.2f %.2f arcsec, sigma %.2f %.2f %.2f arcsec\nwrote %s %s\n",
              title.c_str(), points.size(), last.error_arcsec(0), last.error_arcsec(1), last.error_arcsec(2),
              last.sigma_arcsec(0), last.sigma_arcsec(1), last.sigma_arcsec(2), csv.c_str(), png.c_str());
  return 0;
}

// A scenario's [faults] section is applied where the flight task meets the
// faults (calib-sim, `faults`, `convergence`); a command that would not apply
// it refuses the scenario rather than drop the section silently.
void refuse_faults(const sim::ScenarioConfig& cfg, const std::string& command, const std::string& why) {
  if (!cfg.faults.any()) return;
  throw std::invalid_argument(cfg.source.file + ": [faults]: calib-ground " + command + " does not inject faults (" +
                              why + "); remove the section, or run calib-ground faults --scenario " + cfg.source.file);
}

// The scenario's own seed and run count unless given on the command line.
sim::ScenarioConfig load(const std::string& path, const CLI::Option* seed_opt, const CLI::Option* runs_opt,
                         ExperimentOptions& opt) {
  sim::ScenarioConfig cfg = sim::load_scenario(path);
  if (seed_opt->count() == 0) opt.seed = cfg.seed;
  if (runs_opt != nullptr && runs_opt->count() == 0) opt.runs = cfg.runs;
  return cfg;
}

// calib-ground paper --table N
struct PaperCommand {
  CLI::App* command{nullptr};
  int table{3};
  ExperimentOptions opt;
  CLI::Option* runs{nullptr};
  CLI::Option* seed{nullptr};
  OutputOptions out;
  std::string markers{"calibration"};
};

// --out DIR (and the former --json FILE) of paper and montecarlo.
void add_output_options(CLI::App* command, OutputOptions& out) {
  command->add_option("--out", out.dir,
                      "Output directory (made if missing): summary.json (the rows) and variants.csv (every "
                      "variant: the truth, each method's error, sigma, iterations, rejections); default: none");
  command->add_option("--json", out.json, "Former spelling: the rows alone as JSON to this file (use --out)");
}

void add_paper_command(CLI::App& app, PaperCommand& c) {
  c.command = app.add_subcommand("paper", "Reproduce one of the paper's tables (ours next to theirs)");
  c.command->add_option("--table", c.table, "Table number")->required()->check(CLI::IsMember({1, 2, 3, 4, 5}));
  // --runs and --seed default to the scenario file's `runs` and `seed`.
  c.runs = c.command
               ->add_option("--runs", c.opt.runs, "Monte Carlo variants per tracker count (default: the scenario's)")
               ->check(CLI::Range(2, 100000));
  c.seed = c.command->add_option("--seed", c.opt.seed, "Random seed (default: the scenario's)")
               ->check(sim::unsigned_decimal());
  c.command->add_option("--threads", c.opt.threads, "Worker threads (0: all cores)")->check(CLI::Range(0, 256))->capture_default_str();
  add_output_options(c.command, c.out);
  c.command
      ->add_option("--markers", c.markers,
                   "Tables 1, 2: markers used, 'calibration' (the scenario's, 1 and 16) or 'all'")
      ->check(CLI::IsMember({"calibration", "all"}))
      ->capture_default_str();
}

int run_paper(PaperCommand& c) {
  const char* file = c.table <= 2 ? "/table1.toml" : c.table == 5 ? "/table5.toml" : "/table3.toml";
  sim::ScenarioConfig cfg = load(std::string(scenario_dir()) + file, c.seed, c.runs, c.opt);
  refuse_faults(cfg, "paper", "the paper's tables are its fault-free conditions");
  if (c.table >= 3) return run_experiment(c.table, cfg, c.opt, c.out);
  if (c.markers == "all") use_all_markers(cfg);
  return run_unknown_experiment(c.table, cfg, c.opt, c.out);
}

// calib-ground montecarlo --scenario FILE
struct MonteCarloCommand {
  CLI::App* command{nullptr};
  std::string scenario;
  ExperimentOptions opt;
  CLI::Option* runs{nullptr};
  CLI::Option* seed{nullptr};
  std::vector<int> n_st;
  OutputOptions out;
  bool ablation{false};
  std::string markers{"calibration"};
};

void add_montecarlo_command(CLI::App& app, MonteCarloCommand& c) {
  c.command = app.add_subcommand("montecarlo", "Monte Carlo of any scenario file with every estimator");
  c.command->add_option("--scenario", c.scenario, "Scenario TOML file")->required()->check(CLI::ExistingFile);
  c.runs = c.command
               ->add_option("--runs", c.opt.runs, "Monte Carlo variants per tracker count (default: the scenario's)")
               ->check(CLI::Range(2, 100000));
  c.seed = c.command->add_option("--seed", c.opt.seed, "Random seed (default: the scenario's)")
               ->check(sim::unsigned_decimal());
  c.command->add_option("--threads", c.opt.threads, "Worker threads (0: all cores)")->check(CLI::Range(0, 256))->capture_default_str();
  c.command->add_option("--n-st", c.n_st, "Tracker counts to run (default: 1 3)");
  c.command->add_flag("--referencing", c.opt.referencing, "Also geo-reference the scenario's object");
  add_output_options(c.command, c.out);
  c.command->add_flag("--ablation", c.ablation,
                      "Instead: the onboard filter's ingredients one by one (docs/onboard_filter.md)");
  c.command->add_option("--markers", c.markers, "Unknown-marker scenarios: 'calibration' (the scenario's) or 'all'")
      ->check(CLI::IsMember({"calibration", "all"}))
      ->capture_default_str();
}

int run_montecarlo(MonteCarloCommand& c) {
  ExperimentOptions& opt = c.opt;
  if (!c.n_st.empty()) opt.n_st = c.n_st;
  sim::ScenarioConfig cfg = load(c.scenario, c.seed, c.runs, opt);
  refuse_faults(cfg, "montecarlo", "its ground estimators take the clean sensor outputs");
  if (c.ablation) {
    const ExperimentResult r = run_observer_ablation(cfg, opt);
    print_table(std::cout, 0, "Onboard filter ablation, scenario " + cfg.name + ", " + std::to_string(opt.runs) +
                                  " variants, seed " + std::to_string(opt.seed) + ", arcsec", r.calibration);
    print_written(write_outputs(c.out, 0, r, r.calibration, opt, cfg.source));
    return 0;
  }
  if (!cfg.catalogue.enabled) {
    if (c.markers == "all") use_all_markers(cfg);
    return run_unknown_experiment(0, cfg, opt, c.out);
  }
  const ExperimentResult r = run_known_marker_experiment(cfg, opt);
  print_table(std::cout, 0, title_for(0, r, opt), r.calibration);
  if (opt.referencing) print_table(std::cout, 0, "Geo-referencing, metres", r.referencing);
  print_written(write_outputs(c.out, 0, r, r.calibration, opt, cfg.source));
  return 0;
}

// calib-ground convergence
struct ConvergenceCommand {
  CLI::App* command{nullptr};
  std::string scenario{std::string(scenario_dir()) + "/table3.toml"};
  ExperimentOptions opt;  // the seed
  CLI::Option* seed{nullptr};
  std::uint64_t variant{0};
  int n_st{1};
  std::string out{"."};
};

void add_convergence_command(CLI::App& app, ConvergenceCommand& c) {
  c.command = app.add_subcommand("convergence", "Plot one variant's onboard convergence with +-3 sigma from P");
  c.command->add_option("--scenario", c.scenario, "Scenario TOML file")->check(CLI::ExistingFile)->capture_default_str();
  c.seed = c.command->add_option("--seed", c.opt.seed, "Random seed (default: the scenario's)")
               ->check(sim::unsigned_decimal());
  c.command->add_option("--variant", c.variant, "Variant number")->check(sim::unsigned_decimal())->capture_default_str();
  c.command->add_option("--n-st", c.n_st, "Number of star trackers")->check(CLI::Range(1, 4))->capture_default_str();
  c.command->add_option("--out", c.out, "Output directory (made if missing): convergence.csv and convergence.png")
      ->capture_default_str();
}

int run_convergence_command(ConvergenceCommand& c) {
  const sim::ScenarioConfig cfg = load(c.scenario, c.seed, nullptr, c.opt);
  return run_convergence(cfg, c.opt.seed, c.variant, c.n_st, c.out);
}

// calib-ground export --scenario S --variant k --out DIR
struct ExportCommand {
  CLI::App* command{nullptr};
  std::string scenario;
  ExperimentOptions opt;  // the seed
  CLI::Option* seed{nullptr};
  std::uint64_t variant{0};
  int n_st{0};
  std::string out;
};

void add_export_command(CLI::App& app, ExportCommand& c) {
  c.command = app.add_subcommand("export", "Write one simulated variant as a data set, truth included "
                                           "(docs/data-format.md)");
  c.command->add_option("--scenario", c.scenario, "Scenario TOML file")->required()->check(CLI::ExistingFile);
  c.seed = c.command->add_option("--seed", c.opt.seed, "Random seed (default: the scenario's)")
               ->check(sim::unsigned_decimal());
  c.command->add_option("--variant", c.variant, "Monte Carlo variant index k")
      ->check(sim::unsigned_decimal())
      ->capture_default_str();
  c.command->add_option("--n-st", c.n_st, "Number of star trackers (default: the scenario's)")->check(CLI::Range(1, 16));
  c.command->add_option("--out", c.out, "Data-set folder to write (created if missing)")->required();
}

int run_export(ExportCommand& c) {
  sim::ScenarioConfig cfg = load(c.scenario, c.seed, nullptr, c.opt);
  refuse_faults(cfg, "export", "a data set cannot hold duplicated, reordered, late or NaN samples");
  if (c.n_st > 0) cfg.star_tracker.count = c.n_st;
  const sim::DataSet d = sim::simulate_dataset(cfg, c.opt.seed, c.variant);
  sim::write_dataset(c.out, d);
  std::printf("wrote %s: '%s', %s\n", c.out.c_str(), d.name.c_str(), sim::summary(d).c_str());
  return 0;
}

// calib-ground solve DIR
struct SolveCommand {
  CLI::App* command{nullptr};
  std::string dir;
  SolveOptions opt;
  std::string out{"solve"};
  bool no_plot{false};
};

void add_solve_command(CLI::App& app, SolveCommand& c) {
  c.command = app.add_subcommand("solve", "Calibrate from a data set (docs/data-format.md): theta_hat, C_EK, "
                                          "covariance, chi-square, residuals, outliers");
  c.command->add_option("DIR", c.dir, "Data-set folder")->required()->check(CLI::ExistingDirectory);
  c.command->add_option("--out", c.out,
                        "Output prefix: PREFIX.json, PREFIX_residuals.csv, PREFIX_residuals.png (a moving truth: "
                        "PREFIX_track.csv, PREFIX_track.png)")
      ->capture_default_str();
  c.command->add_option("--outlier-k", c.opt.outlier_k, "Outlier threshold in robust sigmas (1.4826 MAD)")
      ->check(sim::finite_in(1.0, 1e6))
      ->capture_default_str();
  c.command->add_flag("--no-plot", c.no_plot, "Skip the residual PNG (no gnuplot needed)");
}

int run_solve(SolveCommand& c) {
  const sim::DataSet d = sim::read_dataset(c.dir);
  std::printf("read %s: %s\n", c.dir.c_str(), sim::summary(d).c_str());
  const SolveResult r = solve_dataset(d, c.opt);
  print_solve(std::cout, r);
  write_solve_json(c.out + ".json", r);
  std::printf("wrote %s.json\n", c.out.c_str());
  if (!c.no_plot) {
    write_solve_plot(c.out + "_residuals.csv", c.out + "_residuals.png", r);
    std::printf("wrote %s_residuals.csv %s_residuals.png\n", c.out.c_str(), c.out.c_str());
  }
  if (!d.truth_theta.empty()) {
    write_solve_track(c.out + "_track.csv", c.no_plot ? "" : c.out + "_track.png", r, d);
    std::printf("wrote %s_track.csv%s\n", c.out.c_str(), c.no_plot ? "" : (" " + c.out + "_track.png").c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  record_invocation(argc, argv);  // every output's provenance
  CLI::App app{"Ground tool of the camera / star-tracker calibration"};
  app.set_version_flag("--version", std::string("calib-ground ") + calib::version() + " (" + calib::git_describe() + ")");
  app.require_subcommand(1);
  app.footer(
      "Exit codes (the same convention as calib-sim and calib-task): 0 success, 1 error (a bad scenario file\n"
      "or data set, I/O, a failed plot), 2 bad arguments; 'monitor --help' and 'record --help' list their own.");
  PaperCommand paper;
  add_paper_command(app, paper);
  MonteCarloCommand montecarlo;
  add_montecarlo_command(app, montecarlo);
  ConvergenceCommand convergence;
  add_convergence_command(app, convergence);
  ExportCommand export_command;
  add_export_command(app, export_command);
  SolveCommand solve;
  add_solve_command(app, solve);
  FaultCampaignCommand faults(app);
  TrackingCampaignCommand campaign(app);
#ifdef CALIB_HAVE_MONITOR
  // calib-ground monitor: subscribes to the calibration topics (ground/dds).
  MonitorCommand monitor(app);
  // calib-ground record: a rig run from DDS as a data set (ground/dds).
  RecordCommand record(app);
#endif

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // --help, --version: 0; a bad argument: 2, as calib-sim and calib-task
  }
  try {
    if (*paper.command) return run_paper(paper);
#ifdef CALIB_HAVE_MONITOR
    if (monitor.parsed()) return monitor.run();
    if (record.parsed()) return record.run();
#endif
    if (*convergence.command) return run_convergence_command(convergence);
    if (*montecarlo.command) return run_montecarlo(montecarlo);
    if (*export_command.command) return run_export(export_command);
    if (*solve.command) return run_solve(solve);
    if (faults.parsed()) return faults.run();
    if (campaign.parsed()) return campaign.run();
  } catch (const std::exception& e) {
    std::cerr << "calib-ground: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
