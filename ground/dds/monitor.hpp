#pragma once
// The ground monitor / logger of the SIL rig: subscribes to calib_estimate,
// calib_health and calib_truth; logs every sample of each as a CSV row; prints
// one line per estimate; ends at the end of the run (the task's health says
// end_of_run and the estimate it names has arrived) or when nothing arrived for
// --timeout seconds; then prints a summary (final theta_hat, sigma from P, the
// error against truth, arcsec), writes summary.json (theta_hat also as hex
// floats, for bit-exact comparisons) and a PNG of the convergence with +-3
// sigma bounds.
#include <string>

namespace calib::ground {

struct MonitorOptions {
  int domain{0};
  std::string security_dir;      // DDS Security PKI (role `monitor`); empty: plain (docs/security.md)
  std::string out_dir{"sil_out"};
  double timeout_s{30.0};        // end when no sample arrived for this long
  double truth_wait_s{1.0};      // at the end, wait this long for a missing truth sample
  bool plot{true};
  bool quiet{false};             // no line per estimate
  // Follow the next run only: a run whose first health seen already says end
  // of run (the durability-service sample of a run that ended before the
  // monitor joined a --serve or --linger task) is not followed. Off, a late
  // monitor summarises that finished run (docs/dds.md "late joiners").
  bool next_run{false};
};

// Exit status: 0 the run ended (or SIGINT/SIGTERM), 1 error, 2 timed out
// before the end of a run, 3 ambiguous: a second writer of calib_estimate,
// calib_health or calib_tick_ack was alive beside the task's (a second
// calib-task or a rogue on the domain; the summary is of the first writer's
// samples, the other's are in foreign.csv). 3 wins over 2 and 0. Outputs are
// written either way. A new writer after the task's went away is a restart
// (a new incarnation), not a conflict (docs/dds.md "Rogue writers").
int run_monitor(const MonitorOptions& opt);

}  // namespace calib::ground
