#include "calib/ground/dds/monitor_command.hpp"

#include "calib/dds/security.hpp"
#include "calib/sim/cli_checks.hpp"

namespace calib::ground {

MonitorCommand::MonitorCommand(CLI::App& app) {
  sub_ = app.add_subcommand("monitor", "Subscribe to calib-task's estimate and health and the sim's truth over DDS; "
                                       "log CSV, print a summary and a convergence plot. Exit status: 0 end of run "
                                       "(or a signal), 1 error, 2 timeout before the end of a run, 3 ambiguous "
                                       "result: a second writer of estimate, health or tick ack beside the task's "
                                       "(a second calib-task or a rogue; docs/dds.md \"Rogue writers\")");
  sub_->add_option("--domain", opt_.domain, "DDS domain id")->check(CLI::Range(0, 230));
  sub_->add_option("--security", opt_.security_dir,
                   "DDS Security: the PKI directory whose role 'monitor' this process takes (docs/security.md); "
                   "empty: plain (no security)")
      ->envname(dds::kSecurityEnv);
  sub_->add_option("--out,--out-dir", opt_.out_dir,
                   "Output directory (made if missing): estimates.csv, health.csv, truth.csv, exposure_truth.csv "
                   "(and a moving truth's track.csv, track.png), summary.json, "
                   "convergence.csv and .png (--out-dir: the former spelling)")
      ->capture_default_str();
  sub_->add_option("--timeout", opt_.timeout_s, "End when nothing arrived for this many seconds")
      ->check(sim::finite_in(0.1, 86400.0))
      ->capture_default_str();
  sub_->add_flag("--no-plot", no_plot_, "Do not run gnuplot");
  sub_->add_flag("--quiet", opt_.quiet, "No line per estimate");
  sub_->add_flag("--next-run", opt_.next_run,
                 "Follow the next run only: a run that had ended before the monitor joined (a --serve or --linger "
                 "task's last run) is not summarised");
}

int MonitorCommand::run() {
  opt_.plot = !no_plot_;
  return run_monitor(opt_);
}

}  // namespace calib::ground
