#include "calib/ground/dds/recorder_command.hpp"

#include "calib/sim/cli_checks.hpp"

namespace calib::ground {

RecordCommand::RecordCommand(CLI::App& app) {
  sub_ = app.add_subcommand(
      "record",
      "Record a rig run from DDS as a data set (docs/data-format.md): every topic calib-task reads (config, "
      "catalogue, star tracker, GPS, centroids, sim ticks) and the sim's truth (a moving one: theta at each "
      "exposure, truth_theta.csv), written so that calib-sim --replay "
      "DIR gives the live run's estimates bit for bit. Start it before calib-sim, and give calib-sim "
      "--wait-recorders 1. It ends at the end of the run. Exit status: 0 recorded, 1 error, 2 no complete run "
      "(timeout or signal; nothing written), 3 refused: the run cannot be written as a data set that replays it "
      "(samples of two runs or two writers, lost samples, a sample the format cannot hold, ticks a replay would "
      "not play; each reason printed)");
  sub_->add_option("--out", opt_.out_dir, "The data-set folder to write (made if missing)")->required();
  sub_->add_option("--domain", opt_.domain, "DDS domain id")->check(CLI::Range(0, 230))->capture_default_str();
  sub_->add_option("--timeout", opt_.timeout_s, "End when nothing arrived for this many seconds")
      ->check(sim::finite_in(0.1, 86400.0))
      ->capture_default_str();
}

}  // namespace calib::ground
