// The task's marker-pair check (fsw/task/README.md rule 7) on the simulator's
// clean data of the paper's tables: it never fires, and with it on every
// estimate is the one with it off, bit for bit - so the printed tables are
// unchanged by it.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "calib/ground/onboard_replay.hpp"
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

std::uint32_t inconsistent(const TaskHealth& h) {
  return h.centroid.rejected[static_cast<int>(TaskRejectReason::kInconsistentPair)];
}

}  // namespace

// Tables 3 and 4 (table3.toml: Table 4 references with Table 3's calibration)
// and 5 (table5.toml), with 1 and 3 trackers, every variant of the scenario
// (100), through the flight default filter and the paper's observer. Tables 1
// and 2 (table1.toml) have no catalogue: the task is not run on them.
TEST(PairCheck, NeverFiresOnCleanPaperData) {
  const sim::ScenarioConfig t1 = sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/table1.toml");
  EXPECT_FALSE(t1.catalogue.enabled);
  for (const char* file : {"/table3.toml", "/table5.toml"}) {
    for (const int n_st : {1, 3}) {
      sim::ScenarioConfig cfg = sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + file);
      ASSERT_TRUE(cfg.catalogue.enabled) << file;
      cfg.star_tracker.count = n_st;
      const sim::Simulator simulator(cfg);
      const SensorNoise noise = sim::sensor_noise(cfg);
      std::uint64_t pairs = 0;
      for (std::uint64_t k = 0; k < static_cast<std::uint64_t>(cfg.runs); ++k) {
        const sim::VariantData v = simulator.run_variant(cfg.seed, k);
        for (const OnboardConfig& onboard :
             {make_onboard_config(noise, v.camera_model, v.C_EK_model),
              make_paper_observer_config(noise, v.camera_model, v.C_EK_model, cfg.misalignment.sigma_theta_rad)}) {
          TaskConfig on = task_config_for(v, onboard, noise);
          TaskConfig off = on;
          off.pair_check.gate = 0.0;
          ASSERT_GT(on.pair_check.gate, 0.0);
          const ReplayResult a = replay_task(v, on);
          const ReplayResult b = replay_task(v, off);
          EXPECT_EQ(inconsistent(a.health), 0u) << file << " N_ST " << n_st << " variant " << k;
          EXPECT_TRUE(same_bits(a.estimate, b.estimate)) << file << " N_ST " << n_st << " variant " << k;
          EXPECT_EQ(a.health.centroids_applied, b.health.centroids_applied);
          EXPECT_EQ(b.health.marker_pairs_checked, 0u);
          pairs += a.health.marker_pairs_checked;
        }
      }
      // The check did run: a pair per image (3 areas x 12 images, markers 1 and 16), twice per variant.
      EXPECT_EQ(pairs, 2u * 36u * static_cast<std::uint64_t>(cfg.runs)) << file << " N_ST " << n_st;
    }
  }
}
