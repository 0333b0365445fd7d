// The task's recovery from a run of gated markers (TaskConfig::recovery,
// fsw/task/README.md "Recovery") on the simulator's data: it never fires on
// the clean data of the paper's tables (every estimate is the one with it off,
// bit for bit, so the printed tables are unchanged), and it repairs the two
// runs of the fault campaign's goal row that the first area's outliers broke
// (docs/reliability.md "Fault campaigns").
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "calib/core/scoring.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/sim/faults.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

using namespace calib;
using namespace calib::ground;

namespace {

bool same_bits(const CalibrationEstimate& a, const CalibrationEstimate& b) {
  return std::memcmp(a.C_EK.data(), b.C_EK.data(), sizeof(Mat3)) == 0 &&
         std::memcmp(a.P.data(), b.P.data(), sizeof(Mat3)) == 0 && a.accepted == b.accepted &&
         a.rejected == b.rejected && a.sequence == b.sequence;
}

double nees(const sim::VariantData& v, const CalibrationEstimate& e) {
  const Vec3 err = calibration_residual(v.truth.C_EK, e.C_EK);
  return err.dot(e.P.ldlt().solve(err));
}

constexpr double kNees999 = 16.27;  // chi2(3), 99.9 %

}  // namespace

// Tables 3 and 4 (table3.toml) and 5 (table5.toml), 1 and 3 trackers, every
// variant (100), the flight filter and the paper's observer.
TEST(Recovery, NeverFiresOnCleanPaperData) {
  for (const char* file : {"/table3.toml", "/table5.toml"}) {
    for (const int n_st : {1, 3}) {
      sim::ScenarioConfig cfg = sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + file);
      cfg.star_tracker.count = n_st;
      const sim::Simulator simulator(cfg);
      const SensorNoise noise = sim::sensor_noise(cfg);
      for (std::uint64_t k = 0; k < static_cast<std::uint64_t>(cfg.runs); ++k) {
        const sim::VariantData v = simulator.run_variant(cfg.seed, k);
        for (const OnboardConfig& onboard :
             {make_onboard_config(noise, v.camera_model, v.C_EK_model),
              make_paper_observer_config(noise, v.camera_model, v.C_EK_model, cfg.misalignment.sigma_theta_rad)}) {
          const TaskConfig on = task_config_for(v, onboard, noise);
          ASSERT_GT(on.recovery.gated_markers, 0);
          TaskConfig off = on;
          off.recovery.gated_markers = 0;
          const ReplayResult a = replay_task(v, on);
          const ReplayResult b = replay_task(v, off);
          EXPECT_EQ(a.health.gated_runs, 0u) << file << " N_ST " << n_st << " variant " << k;
          EXPECT_EQ(a.health.recovery_log_overflow, 0u) << file << " N_ST " << n_st << " variant " << k;
          EXPECT_TRUE(same_bits(a.estimate, b.estimate)) << file << " N_ST " << n_st << " variant " << k;
          EXPECT_EQ(a.health.centroids_applied, b.health.centroids_applied);
        }
      }
    }
  }
}

// faults_table3.toml's goal row (5 % centroid outliers of 20 sigma, 2 %
// misidentified markers, from the start of the run): variants 30 and 84 are
// the two runs an outlier perpendicular to the marker pair broke in the first
// area (docs/reliability.md). Without the recovery they are broken; with it
// the outlier is rolled back and the NEES is below chi2(3)'s 99.9 % quantile.
TEST(Recovery, RepairsTheFaultCampaignsBrokenGoalRuns) {
  sim::ScenarioConfig cfg = sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/faults_table3.toml");
  // The campaign's goal row: every other fault of the section off.
  sim::FaultConfig& f = cfg.faults;
  ASSERT_GT(f.centroid_outlier_fraction, 0.0);
  ASSERT_GT(f.misidentified_fraction, 0.0);
  for (double* other : {&f.tracker_dropout_fraction, &f.tracker_stuck_fraction, &f.gps_outage_fraction,
                        &f.gps_jump_fraction, &f.duplicate_fraction, &f.reorder_fraction, &f.late_fraction,
                        &f.timestamp_jitter_s, &f.nan_fraction}) {
    *other = 0.0;
  }
  const sim::Simulator simulator(cfg);
  const SensorNoise noise = sim::sensor_noise(cfg);
  for (const std::uint64_t k : {30u, 84u}) {
    sim::VariantData v = simulator.run_variant(cfg.seed, k);
    (void)sim::apply_faults(cfg, v);
    const TaskConfig on = task_config_for(v, make_onboard_config(noise, v.camera_model, v.C_EK_model), noise);
    TaskConfig off = on;
    off.recovery.gated_markers = 0;
    const ReplayResult a = replay_task(v, on);
    const ReplayResult b = replay_task(v, off);
    EXPECT_GT(nees(v, b.estimate), kNees999) << "variant " << k;
    EXPECT_LT(nees(v, a.estimate), kNees999) << "variant " << k;
    EXPECT_GE(a.health.recoveries, 1u) << "variant " << k;
    EXPECT_GE(a.health.centroid.rejected[static_cast<int>(TaskRejectReason::kRolledBack)], 1u) << "variant " << k;
    EXPECT_EQ(a.health.recovery_abandoned, 0u) << "variant " << k;
  }
}
