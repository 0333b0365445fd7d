#pragma once
// The sensor error model the weighted estimators, the bound and the onboard
// tuning assume: the scenario's specification, not its random draws. It lives
// with the simulator because the scenario file is the sensor specification;
// ground (estimators, bound) and sim/dds (the config calib-sim publishes) use it.
#include "calib/sim/config.hpp"
#include "calib/task/onboard_tuning.hpp"

namespace calib::sim {

// N synchronous trackers averaged divide the tracker sigma by sqrt(N); the
// uniform reading error U(-h, h) has sigma h / sqrt(3).
SensorNoise sensor_noise(const ScenarioConfig& cfg);

}  // namespace calib::sim
