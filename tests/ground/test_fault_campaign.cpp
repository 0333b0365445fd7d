// Fault campaigns: what the flight task refuses of each injected fault
// (sim/faults.hpp, replayed in-process as calib-sim plays it), and the
// campaign's statistics (ground/fault_campaign.hpp).
#include <gtest/gtest.h>

#include <cstring>
#include <set>
#include <string>

#include "calib/ground/fault_campaign.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/sim/faults.hpp"
#include "calib/sim/playback.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

using namespace calib;
using namespace calib::ground;
using sim::FaultConfig;
using sim::FaultKind;

namespace {

constexpr int kTracker = kInputIndex<StarTrackerSample>;
constexpr int kGps = kInputIndex<GpsFix>;
constexpr int kCentroid = kInputIndex<MarkerCentroid>;
constexpr std::uint64_t kVariants = 4;

struct Fixture {
  sim::ScenarioConfig cfg = sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/table3.toml");
  sim::Simulator simulator{cfg};
};
const Fixture& fixture() {
  static const Fixture f;
  return f;
}

ReplayResult replay(const sim::VariantData& v) {
  const sim::ScenarioConfig& cfg = fixture().cfg;
  return replay_task(v, task_config_for(v, make_onboard_config(sim::sensor_noise(cfg), v.camera_model, v.C_EK_model), sim::sensor_noise(cfg)));
}

std::uint32_t refused(const TaskHealth& h, int input, TaskRejectReason r) {
  const InputCounters& c = input == kTracker ? h.star_tracker : input == kGps ? h.gps : h.centroid;
  return c.rejected[static_cast<std::size_t>(r)];
}
std::uint32_t refused_total(const TaskHealth& h, int input) {
  return (input == kTracker ? h.star_tracker : input == kGps ? h.gps : h.centroid).rejected_total;
}
std::uint32_t gated(const TaskHealth& h) { return h.core_rejected[static_cast<std::size_t>(Status::kInnovationGate)]; }

bool catalogued(const sim::VariantData& v, std::uint32_t marker_id) {
  for (const CatalogueEntry& e : v.catalogue) {
    if (e.marker_id == marker_id) return true;
  }
  return false;
}

// One variant clean and with `f`, both through the task.
struct Case {
  sim::VariantData clean, faulted;
  sim::FaultLog log;
  ReplayResult clean_run, faulted_run;
};
Case run_case(const FaultConfig& f, std::uint64_t k) {
  Case c;
  c.clean = fixture().simulator.run_variant(k);
  c.faulted = c.clean;
  sim::ScenarioConfig cfg = fixture().cfg;
  cfg.faults = f;
  c.log = sim::apply_faults(cfg, c.faulted);
  c.clean_run = replay(c.clean);
  c.faulted_run = replay(c.faulted);
  return c;
}

// Catalogued centroids of the images an image-level fault hit.
std::uint32_t catalogued_centroids_of_hit_images(const Case& c, FaultKind kind) {
  std::set<std::uint32_t> images;
  for (const sim::FaultRecord& r : c.log.records) {
    if (r.kind == kind) images.insert(static_cast<std::uint32_t>(r.value));
  }
  std::uint32_t n = 0;
  for (const MarkerCentroid& m : c.clean.centroids) n += (images.count(m.image_id) != 0 && catalogued(c.clean, m.marker_id)) ? 1 : 0;
  return n;
}

// The first exposure of the second area: the filter has converged on the first.
double second_area_start(const sim::VariantData& v) {
  for (const sim::ExposureTruth& e : v.truth.exposures) {
    if (e.area_index == 2) return e.t_s;
  }
  return 0.0;
}

}  // namespace

TEST(FaultCampaign, ChiSquareQuantilesMatchTheTables) {
  // Abramowitz and Stegun, Table 26.8.
  EXPECT_NEAR(chi_square_quantile(0.025, 30.0), 16.791, 0.02);
  EXPECT_NEAR(chi_square_quantile(0.975, 30.0), 46.979, 0.02);
  EXPECT_NEAR(chi_square_quantile(0.025, 100.0), 74.222, 0.02);
  EXPECT_NEAR(chi_square_quantile(0.975, 100.0), 129.561, 0.02);
  const std::array<double, 2> band = mean_nees_band(50);
  EXPECT_NEAR(band[0], 117.985 / 50.0, 0.002);  // chi2(150)
  EXPECT_NEAR(band[1], 185.800 / 50.0, 0.002);
}

TEST(FaultCampaign, RowsAreEachKindAloneThenTheGoalThenAll) {
  const sim::ScenarioConfig cfg = sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/faults_table3.toml");
  const std::vector<CampaignRow> rows = campaign_rows(cfg.faults);
  ASSERT_EQ(rows.size(), static_cast<std::size_t>(sim::kFaultKindCount) + 2);
  EXPECT_EQ(rows[0].name, "centroid_outlier");
  EXPECT_EQ(rows[0].faults.centroid_outlier_fraction, 0.05);
  EXPECT_EQ(rows[0].faults.misidentified_fraction, 0.0);
  EXPECT_EQ(rows[0].faults.timestamp_jitter_s, 0.0);
  EXPECT_EQ(rows[9].name, "timestamp_jitter");
  EXPECT_EQ(rows[9].faults.timestamp_jitter_s, 0.001);
  EXPECT_EQ(rows[9].faults.nan_fraction, 0.0);
  EXPECT_EQ(rows[11].name, "goal");
  EXPECT_EQ(rows[11].faults.misidentified_fraction, 0.02);
  EXPECT_EQ(rows[11].faults.centroid_outlier_fraction, 0.05);
  EXPECT_EQ(rows[11].faults.gps_jump_fraction, 0.0);
  EXPECT_EQ(rows[12].name, "all");
  EXPECT_TRUE(campaign_rows(FaultConfig{}).empty());
}

TEST(FaultCampaign, NanSamplesAreRefusedAsNonFiniteOneEach) {
  FaultConfig f;
  f.nan_fraction = 0.02;
  for (std::uint64_t k = 0; k < kVariants; ++k) {
    const Case c = run_case(f, k);
    for (const int input : {kTracker, kGps, kCentroid}) {
      EXPECT_EQ(refused(c.clean_run.health, input, TaskRejectReason::kNonFinite), 0u);
      EXPECT_EQ(refused(c.faulted_run.health, input, TaskRejectReason::kNonFinite), c.log.count(FaultKind::kNan, input))
          << "variant " << k << " input " << input;
    }
    EXPECT_GT(c.log.count(FaultKind::kNan), 0u);
  }
}

// A duplicated centroid is refused as a duplicate. A duplicated tracker sample
// or GPS fix is taken (the task has no duplicate rule for them) and is
// harmless: its bracket is the same, so the estimate is the clean run's bit for bit.
TEST(FaultCampaign, DuplicatedCentroidsAreRefusedAndDuplicatedSensorSamplesAreHarmless) {
  FaultConfig f;
  f.duplicate_fraction = 0.05;
  for (std::uint64_t k = 0; k < kVariants; ++k) {
    const Case c = run_case(f, k);
    std::uint32_t known = 0;
    for (const sim::FaultRecord& r : c.log.records) {
      known += (r.sample.input == kCentroid && catalogued(c.clean, r.sample.id)) ? 1 : 0;
    }
    EXPECT_GT(c.log.count(FaultKind::kDuplicate, kTracker), 0u);
    EXPECT_EQ(refused(c.faulted_run.health, kCentroid, TaskRejectReason::kDuplicate), known) << "variant " << k;
    EXPECT_EQ(refused_total(c.faulted_run.health, kTracker), refused_total(c.clean_run.health, kTracker));
    EXPECT_EQ(refused_total(c.faulted_run.health, kGps), refused_total(c.clean_run.health, kGps));
    EXPECT_EQ(c.faulted_run.health.star_tracker.accepted,
              c.clean_run.health.star_tracker.accepted + c.log.count(FaultKind::kDuplicate, kTracker));
    EXPECT_EQ(std::memcmp(c.faulted_run.estimate.theta_hat.data(), c.clean_run.estimate.theta_hat.data(),
                          sizeof(Vec3)), 0)
        << "variant " << k;
  }
}

TEST(FaultCampaign, ReorderedSamplesAreRefusedAsOutOfOrderOneEach) {
  FaultConfig f;
  f.reorder_fraction = 0.03;
  for (std::uint64_t k = 0; k < kVariants; ++k) {
    const Case c = run_case(f, k);
    std::uint32_t known = 0;
    for (const sim::FaultRecord& r : c.log.records) {
      known += (r.sample.input == kCentroid && catalogued(c.clean, r.sample.id)) ? 1 : 0;
    }
    for (const int input : {kTracker, kGps}) {
      EXPECT_EQ(refused(c.faulted_run.health, input, TaskRejectReason::kOutOfOrder), c.log.count(FaultKind::kReorder, input))
          << "variant " << k << " input " << input;
    }
    // A reordered centroid of an uncatalogued marker is refused first as unknown, as in the clean run.
    EXPECT_EQ(refused(c.faulted_run.health, kCentroid, TaskRejectReason::kOutOfOrder), known) << "variant " << k;
    EXPECT_EQ(refused(c.faulted_run.health, kCentroid, TaskRejectReason::kUnknownMarker),
              refused(c.clean_run.health, kCentroid, TaskRejectReason::kUnknownMarker));
  }
}

// Late by 1 s: a tracker sample or fix arrives after later-stamped ones and is
// refused; a centroid arrives after the rest of its image, in the same tick, and is taken.
TEST(FaultCampaign, LateSensorSamplesAreRefusedAsOutOfOrderLateCentroidsAreTaken) {
  FaultConfig f;
  f.late_fraction = 0.03;
  for (std::uint64_t k = 0; k < kVariants; ++k) {
    const Case c = run_case(f, k);
    for (const int input : {kTracker, kGps}) {
      EXPECT_GT(c.log.count(FaultKind::kLate, input), 0u);
      EXPECT_EQ(refused(c.faulted_run.health, input, TaskRejectReason::kOutOfOrder), c.log.count(FaultKind::kLate, input))
          << "variant " << k << " input " << input;
    }
    EXPECT_EQ(refused_total(c.faulted_run.health, kCentroid), refused_total(c.clean_run.health, kCentroid));
    EXPECT_EQ(c.faulted_run.health.centroids_applied, c.clean_run.health.centroids_applied);
  }
}

// Each wild fix costs itself and the fix after it (docs/reliability.md): a
// fix is compared with the previous one when that is within max_gps_gap_s.
// So a wild fix that opens a stream (the first of a pass) is taken, and only
// the good fix after it is refused (docs/reliability.md "Fault campaigns").
TEST(FaultCampaign, GpsJumpsAreRefusedAsImplausibleWithTheFixAfter) {
  FaultConfig f;
  f.gps_jump_fraction = 0.03;
  const double max_gap = TaskConfig{}.interpolation.max_gps_gap_s;
  std::uint32_t openers = 0;
  for (std::uint64_t k = 0; k < kVariants; ++k) {
    const Case c = run_case(f, k);
    const std::vector<GpsFix>& g = c.clean.gps;
    std::uint32_t expected = 0;
    for (const sim::FaultRecord& r : c.log.records) {
      for (std::size_t i = 0; i < g.size(); ++i) {
        if (g[i].t_s != r.sample.t_s) continue;
        const bool compared = i > 0 && g[i].t_s - g[i - 1].t_s <= max_gap;
        expected += compared ? 1 : 0;
        openers += compared ? 0 : 1;
        expected += (i + 1 < g.size() && g[i + 1].t_s - g[i].t_s <= max_gap) ? 1 : 0;
      }
    }
    EXPECT_GT(expected, 0u);
    EXPECT_EQ(refused(c.faulted_run.health, kGps, TaskRejectReason::kImplausible), expected) << "variant " << k;
  }
  EXPECT_GT(openers, 0u);  // the case is exercised
}

// A dropout longer than max_tracker_gap_s (1 s), an outage longer than
// max_gps_gap_s (5 s): every catalogued centroid of the image is a sample gap.
TEST(FaultCampaign, DropoutsAndOutagesRefuseTheirImagesAsSampleGaps) {
  for (const FaultKind kind : {FaultKind::kTrackerDropout, FaultKind::kGpsOutage}) {
    FaultConfig f;
    (kind == FaultKind::kTrackerDropout ? f.tracker_dropout_fraction : f.gps_outage_fraction) = 0.15;
    for (std::uint64_t k = 0; k < kVariants; ++k) {
      const Case c = run_case(f, k);
      EXPECT_EQ(refused(c.clean_run.health, kCentroid, TaskRejectReason::kSampleGap), 0u);
      EXPECT_EQ(refused(c.faulted_run.health, kCentroid, TaskRejectReason::kSampleGap),
                catalogued_centroids_of_hit_images(c, kind))
          << sim::to_string(kind) << " variant " << k;
    }
  }
}

// Once the filter has converged on the first area, every 20-sigma outlier and
// every misidentified marker is refused, by the marker-pair check (with its
// partner: two catalogued markers an image) or else by the innovation gate, and
// every image of a stuck tracker by the gate (the pair check cannot see an
// attitude error); nothing else is refused. (Before that the gate cannot:
// docs/reliability.md.)
TEST(FaultCampaign, AfterTheFirstAreaEveryGrossErrorIsRefused) {
  for (const FaultKind kind : {FaultKind::kCentroidOutlier, FaultKind::kMisidentified, FaultKind::kTrackerStuck}) {
    for (std::uint64_t k = 0; k < kVariants; ++k) {
      FaultConfig f;
      f.centroid_outlier_fraction = kind == FaultKind::kCentroidOutlier ? 0.1 : 0.0;
      f.misidentified_fraction = kind == FaultKind::kMisidentified ? 0.1 : 0.0;
      f.tracker_stuck_fraction = kind == FaultKind::kTrackerStuck ? 0.15 : 0.0;
      f.start_s = second_area_start(fixture().simulator.run_variant(k));
      const Case c = run_case(f, k);
      std::uint32_t expected = 0;
      if (kind == FaultKind::kTrackerStuck) {
        expected = catalogued_centroids_of_hit_images(c, kind);
      } else {
        for (const sim::FaultRecord& r : c.log.records) expected += catalogued(c.clean, r.sample.id) ? 1 : 0;
      }
      EXPECT_GT(expected, 0u) << sim::to_string(kind) << " variant " << k;
      const TaskHealth& h = c.faulted_run.health;
      const std::uint32_t pair = refused(h, kCentroid, TaskRejectReason::kInconsistentPair);
      EXPECT_EQ(gated(c.clean_run.health), 0u);
      EXPECT_EQ(refused(c.clean_run.health, kCentroid, TaskRejectReason::kInconsistentPair), 0u);
      if (kind == FaultKind::kTrackerStuck) {
        EXPECT_EQ(pair, 0u) << "variant " << k;
        EXPECT_EQ(gated(h), expected) << "variant " << k;
      } else {
        // Each fault refused, by the pair check (itself and its partner, which
        // may be a fault too) or by the gate (itself): between one and two
        // refusals per fault, the pair check's in pairs.
        EXPECT_GE(pair + gated(h), expected) << sim::to_string(kind) << " variant " << k;
        EXPECT_LE(pair + gated(h), 2 * expected) << sim::to_string(kind) << " variant " << k;
        EXPECT_EQ(pair % 2, 0u) << sim::to_string(kind) << " variant " << k;
      }
      // Nothing else: what the calibrator took is the clean run's less these.
      EXPECT_EQ(h.centroids_applied + pair + gated(h), c.clean_run.health.centroids_applied)
          << sim::to_string(kind) << " variant " << k;
    }
  }
}

// The goal, over 20 variants: 5 % centroid outliers of 20 sigma and 2 %
// misidentified markers keep the onboard sigma within 10 % of the clean run's
// and the mean NEES in its band - when the faults start after the first area.
TEST(FaultCampaign, GoalIsMetOnceTheFilterHasConverged) {
  sim::ScenarioConfig cfg = sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/faults_table3.toml");
  cfg.faults = campaign_rows(cfg.faults)[11].faults;
  ASSERT_EQ(campaign_rows(cfg.faults).size(), 3u);  // outliers, misidentified, goal
  cfg.faults.start_s = second_area_start(fixture().simulator.run_variant(0));
  FaultCampaignOptions opt;
  opt.runs = 20;
  opt.threads = 2;
  opt.progress = false;
  const FaultCampaignResult r = run_fault_campaign(cfg, opt);
  ASSERT_EQ(r.rows.back().name, "goal");
  const CampaignRowResult& goal = r.rows.back();
  EXPECT_GT(goal.injected[static_cast<std::size_t>(FaultKind::kCentroidOutlier)], 0u);
  EXPECT_GT(goal.injected[static_cast<std::size_t>(FaultKind::kMisidentified)], 0u);
  EXPECT_GT(goal.gated() + goal.rejected[kCentroid][static_cast<int>(TaskRejectReason::kInconsistentPair)], 0u);
  EXPECT_TRUE(meets_goal(goal, r)) << to_json(r).dump(2);
  EXPECT_TRUE(meets_goal(r.clean, r));
}
