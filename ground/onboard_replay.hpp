#pragma once
// Runs the flight calibration task in-process over a variant's sensor outputs,
// in the order and on the ticks the DDS sim process uses (sim/playback.hpp), so
// the result is the one calib-task computes in the SIL rig.
#include <vector>

#include "calib/sim/dataset.hpp"
#include "calib/sim/variant.hpp"
#include "calib/task/calibration_task.hpp"

namespace calib::ground {

struct ReplayResult {
  CalibrationEstimate estimate;              // after the last tick
  TaskHealth health;
  std::vector<CalibrationEstimate> history;  // every new estimate (if requested)
};

// TaskConfig of a variant: its camera model, C*_EK, Earth orientation and
// tracker count, with the given onboard filter configuration; the marker-pair
// check at the flight default gate with the noise of the sensor specification
// (as calib-task's dds::task_config).
TaskConfig task_config_for(const sim::VariantData& v, const OnboardConfig& onboard, const SensorNoise& noise);

ReplayResult replay_task(const sim::VariantData& v, const TaskConfig& config, bool keep_history = false);

// A data set (sim/dataset.hpp) through the flight filter tuned from the set's
// sensor specification and its onboard settings (make_task_config), as
// calib-task runs it when the set is played over DDS (calib-sim --replay).
TaskConfig task_config_for(const sim::DataSet& d);
ReplayResult replay_task(const sim::DataSet& d, bool keep_history = false);

}  // namespace calib::ground
