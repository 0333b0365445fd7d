#pragma once
// `calib-ground record`: the recorder of a rig run. Subscribes to every topic
// calib-task reads - calib_config, calib_catalogue, calib_star_tracker,
// calib_gps, calib_centroid, calib_sim_tick - and the sim's calib_truth, and
// writes the run as a data set of docs/data-format.md that `calib-sim
// --replay DIR` plays to a calib-task with the live run's estimates, bit for
// bit ("Recording a rig run" there). The logic is RunRecording
// (recorder_run.hpp); this is its DDS loop.
//
// It ends when the run has ended (the sim's last tick and everything it
// announced, config and catalogue) or when nothing arrived for --timeout
// seconds. Start it before calib-sim and give calib-sim --wait-recorders 1:
// the sensor topics are volatile, a recorder that joins late has missed
// samples (and refuses the run).
#include <string>

namespace calib::ground {

struct RecorderOptions {
  int domain{0};
  std::string out_dir;       // the data-set folder (made if missing)
  double timeout_s{30.0};    // end when no sample arrived for this long
  double truth_wait_s{1.0};  // at the end, wait this long for a missing truth sample (optional in a data set)
};

// Exit status: 0 the run was recorded (and read back bit for bit); 1 error
// (DDS, the folder cannot be made); 2 no complete run (timeout or
// SIGINT/SIGTERM before its end): nothing written; 3 refused: the run cannot
// be written as a data set that replays it (every reason printed). The samples
// taken, written and not written (with why) are printed per topic in each case.
int run_recorder(const RecorderOptions& opt);

}  // namespace calib::ground
