#pragma once
// The variant a SIL run plays, built the way the ground tool builds it (same
// scenario file, seed, variant index and tracker count give the same data as
// calib-ground's Monte Carlo and as ground::replay_task), plus what calib-sim
// publishes about it. Shared by calib-sim, the end-to-end tests and the
// latency benchmark.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "calib/dds/convert.hpp"
#include "calib/sim/config.hpp"
#include "calib/sim/dataset.hpp"
#include "calib/sim/variant.hpp"
#include "calib/task/input_channels.hpp"

namespace calib::sil {

// Default scenario: the paper's Table 3 (sim/scenarios/table3.toml).
std::string default_scenario_path();

struct SilOptions {
  std::string scenario_path{default_scenario_path()};
  std::optional<std::uint64_t> seed;   // default: the scenario's seed
  std::uint64_t variant{0};
  std::optional<int> n_st;             // default: the scenario's star_tracker.count
  // The onboard filter's tuning for a moving theta (docs/tracking.md), sent
  // on the config topic, in the units of `calib-ground campaign`; all zero
  // (the default): the constant-theta filter of the paper.
  Vec3 onboard_rw_arcsec_per_sqrt_hour{Vec3::Zero()};  // random walk of theta, per axis (x, y, z)
  double onboard_harmonic_sigma_arcsec{0.0};      // two orbital harmonics per axis: prior sigma of each coefficient
  double onboard_rate_sigma_arcsec_per_day{0.0};  // a rate state per axis: its prior sigma
};

struct SilRun {
  sim::ScenarioConfig cfg;             // after the seed and tracker-count overrides
  std::uint64_t seed{0};
  sim::VariantData v;
  dds::RunSetup setup;                 // what calib_config carries
  std::vector<double> ticks;           // sim::tick_times(v, period, max_wait + period)
  bool has_truth{true};                // false: a data set without truth (no Truth sample is published)
  // A moving truth (sim::moving_truth, a data set's truth_theta): theta at
  // each exposure, published as calib_exposure_truth; empty: theta constant.
  std::vector<sim::ExposureTheta> truth_theta;
};

// Throws (std::exception) on a bad scenario file or option.
SilRun make_sil_run(const SilOptions& opt);

// A data set (docs/data-format.md) as the run calib-sim plays with --replay:
// its streams and set-up, the rig's ticks, no scenario (cfg.name is the set's
// name, seed 0). Throws like make_sil_run.
SilRun make_replay_run(const sim::DataSet& d);

// What calib_config carries for a variant and a sensor specification.
dds::RunSetup run_setup(const sim::VariantData& v, const SensorNoise& noise);

// The SilOptions' onboard tuning into s (the harmonics at the scenario's
// motion period, sim::motion_period_s); nothing when it is all zero.
void apply_onboard_tuning(const SilOptions& opt, const sim::ScenarioConfig& cfg, dds::RunSetup& s);

// The tick grid of the rig (sim::rig_tick_times) with, for the final flush,
// the flight default TaskConfig::max_wait_s (the same as ground::replay_task).
std::vector<double> sil_tick_times(const sim::VariantData& v);

// Largest number of samples of each input (by kInputIndex) delivered at one tick.
using TickLoad = std::array<std::size_t, kInputCount>;
TickLoad max_tick_load(const sim::VariantData& v, const std::vector<double>& ticks);

// Empty if calib-task can play the run: its staging capacities
// (calib/dds/inputs.hpp), its catalogue and tracker bounds, and at least one
// catalogued marker; otherwise a message saying what does not fit.
std::string check_capacities(const SilRun& run);

}  // namespace calib::sil
