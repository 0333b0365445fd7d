#pragma once
// The sensor error model the weighted estimators, the bound and the onboard
// tuning assume: the scenario's specification, not its random draws.
#include "sim/config.hpp"
#include "task/onboard_tuning.hpp"

namespace calib::ground {

using calib::SensorNoise;

// N synchronous trackers averaged divide the tracker sigma by sqrt(N); the
// uniform reading error U(-h, h) has sigma h / sqrt(3).
SensorNoise sensor_noise(const sim::ScenarioConfig& cfg);

}  // namespace calib::ground
