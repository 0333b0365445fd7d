#pragma once
// The deterministic part of an imaging pass: exposure times, sensor sample
// times and the spacecraft state at each of them. It depends on the scenario
// only, so the Simulator builds it once and every Monte Carlo variant reuses it.
//
// Time grid: exposures are 1..N with `interval_s` between them and an extra
// `extra_gap_s` after image `gap_after_image`; the sequence is centred on the
// closest approach, and its first exposure is rounded to `exposure_grid_s`.
// Sensor samples fall at t = j / rate_hz (integer j) from the first exposure
// minus the margin to the last plus the margin. With the defaults (0.5 s grid,
// 7 s and 18 s steps, 4 Hz and 2 Hz) every exposure coincides with a star
// tracker and a GPS sample, so interpolating at an exposure returns that sample.
#include <vector>

#include "calib/sim/area.hpp"
#include "calib/sim/config.hpp"
#include "calib/sim/earth.hpp"
#include "calib/sim/orbit.hpp"

namespace calib::sim {

struct PassGeometry {
  Area area;
  std::vector<double> exposure_t;          // s, image n at index n-1
  std::vector<double> yaw_rad;             // per image: +yaw up to gap_after_image, -yaw after
  std::vector<EarthFixedState> exposures;  // state at exposure_t
  std::vector<EarthFixedState> tracker;    // state at the star-tracker sample times
  std::vector<EarthFixedState> gps;        // state at the GPS sample times
  bool exposures_on_tracker_grid{false};
  bool exposures_on_gps_grid{false};
};

// Exposure offsets from the first exposure (first is 0).
std::vector<double> exposure_offsets(const ImagingConfig& cfg);

// Exposure times of a pass whose closest approach is at t_closest_s.
std::vector<double> exposure_times(const ImagingConfig& cfg, double t_closest_s);

// t = j / rate_hz for all integers j with t0 <= t <= t1.
std::vector<double> sample_times(double rate_hz, double t0_s, double t1_s);

// Time span of the orbit needed for the scenario's passes (nominal times plus
// half a pass, the margins and slack for the closest-approach search).
double required_orbit_span(const ScenarioConfig& cfg);

PassGeometry build_pass(const Area& area, const ScenarioConfig& cfg, const Orbit& orbit);

}  // namespace calib::sim
