#include "calib/sim/dds/sil_run.hpp"

#include <algorithm>

#include "calib/common/build_info.hpp"
#include "calib/dds/inputs.hpp"
#include "calib/task/calibration_task.hpp"
#include "calib/sim/faults.hpp"
#include "calib/sim/motion.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/playback.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/simulator.hpp"


namespace calib::sil {

std::string default_scenario_path() { return std::string(scenario_dir()) + "/table3.toml"; }

std::vector<double> sil_tick_times(const sim::VariantData& v) {
  return sim::rig_tick_times(v, TaskConfig{}.max_wait_s);
}

SilRun make_sil_run(const SilOptions& opt) {
  SilRun r;
  r.cfg = sim::load_scenario(opt.scenario_path);
  if (opt.n_st) r.cfg.star_tracker.count = *opt.n_st;
  r.seed = opt.seed ? *opt.seed : r.cfg.seed;
  r.cfg.seed = r.seed;  // as ground::run_known_marker_experiment does
  const sim::Simulator simulator(r.cfg);
  r.v = simulator.run_variant(r.seed, opt.variant);
  (void)sim::apply_faults(r.cfg, r.v);  // the scenario's [faults], if any: what ground::replay_task plays too
  r.setup = run_setup(r.v, sim::sensor_noise(r.cfg));
  apply_onboard_tuning(opt, r.cfg, r.setup);
  r.ticks = sil_tick_times(r.v);
  r.truth_theta = sim::moving_truth(r.v);
  return r;
}

void apply_onboard_tuning(const SilOptions& opt, const sim::ScenarioConfig& cfg, dds::RunSetup& s) {
  const Vec3 rw_rad = opt.onboard_rw_arcsec_per_sqrt_hour * kRadPerArcsec;
  s.onboard.theta_random_walk = rw_rad.cwiseProduct(rw_rad) / 3600.0;  // rad^2/s
  if (opt.onboard_harmonic_sigma_arcsec > 0.0 || opt.onboard_rate_sigma_arcsec_per_day > 0.0) {
    // As calib-ground campaign's harmonic-state filters (tracking_campaign.cpp).
    s.onboard.harmonic_period_s = sim::motion_period_s(cfg);
    s.onboard.harmonics = opt.onboard_harmonic_sigma_arcsec > 0.0 ? kMaxMotionHarmonics : 0;
    s.onboard.harmonic_sigma_rad = opt.onboard_harmonic_sigma_arcsec * kRadPerArcsec;
    s.onboard.theta_rate_sigma_rad_per_s = opt.onboard_rate_sigma_arcsec_per_day * kRadPerArcsec / 86400.0;
  }
}

dds::RunSetup run_setup(const sim::VariantData& v, const SensorNoise& noise) {
  dds::RunSetup s;
  s.camera = v.camera_model;
  s.C_EK_model = v.C_EK_model;
  s.eop = v.eop;
  s.n_trackers = v.n_trackers;
  s.noise = noise;
  s.catalogue_count = static_cast<std::uint32_t>(v.catalogue.size());
  return s;
}

SilRun make_replay_run(const sim::DataSet& d) {
  SilRun r;
  r.cfg.name = d.name;
  r.v = d.v;
  r.setup = run_setup(r.v, d.noise);
  r.setup.onboard = d.onboard;
  r.ticks = sil_tick_times(r.v);
  r.has_truth = d.has_truth;
  if (d.has_truth) r.truth_theta = d.truth_theta;
  return r;
}

TickLoad max_tick_load(const sim::VariantData& v, const std::vector<double>& ticks) {
  TickLoad worst{};
  sim::PlaybackCursor cursor;
  for (const double t : ticks) {
    TickLoad now{};
    sim::deliver_until(v, t, cursor, [&]<class S>(const S&) { ++now[kInputIndex<S>]; });
    for (int i = 0; i < kInputCount; ++i) worst[i] = std::max(worst[i], now[i]);
  }
  return worst;
}

std::string check_capacities(const SilRun& run) {
  std::string err;
  // The configuration as calib-task will check it (a data set's [onboard]
  // values can be outside what the task accepts on the wire).
  calib_msg_CalibrationConfig cfg{};
  dds::to_msg(run.setup, 0, nullptr, cfg);
  dds::RunSetup back;
  const char* field = nullptr;
  if (dds::from_msg(cfg, back, &field) != Status::kOk) {
    err += std::string("config: ") + (field != nullptr ? field : "?") +
           " outside what calib-task accepts (docs/dds.md \"Rogue writers\"); ";
  }
  const TickLoad load = max_tick_load(run.v, run.ticks);
  for_each_input([&]<class S>(std::type_identity<S>) {
    const std::size_t n = load[kInputIndex<S>];
    const int cap = dds::InputWire<S>::staging * dds::kPerMessage<S>;  // a tick's messages are full but its last
    if (n > static_cast<std::size_t>(cap)) {
      err += std::string(InputTraits<S>::name) + ": " + std::to_string(n) + " samples at one tick, calib-task stages " +
             std::to_string(cap) + "; ";
    }
  });
  if (run.v.catalogue.empty()) {
    err += "catalogue: no known marker (catalogue.enabled = false, or none imaged): calib-task calibrates on "
           "catalogued markers only (unknown markers: calib-ground paper --table 1); ";
  }
  if (run.v.catalogue.size() > static_cast<std::size_t>(kMaxCatalogueEntries)) {
    err += "catalogue: " + std::to_string(run.v.catalogue.size()) + " entries, calib-task holds " +
           std::to_string(kMaxCatalogueEntries) + "; ";
  }
  if (run.v.n_trackers < 1 || run.v.n_trackers > kMaxTrackers) {
    err += "star trackers: " + std::to_string(run.v.n_trackers) + ", calib-task takes 1.." +
           std::to_string(kMaxTrackers) + "; ";
  }
  return err;
}

}  // namespace calib::sil
