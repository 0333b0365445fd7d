// The recovery from a run of gated markers (TaskConfig::recovery,
// fsw/task/README.md "Recovery"): on the synthetic pass with two catalogued
// markers an image (as Table 3), a 20-sigma centroid outlier perpendicular to
// the pair in the first image passes the marker-pair check and, the prior
// being the misalignment's spread, the innovation gate too. Without the
// recovery it breaks the estimate (the good markers after it are gated); with
// it the outlier is rolled back and the estimate is the one of the run
// without it, bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <numeric>
#include <utility>
#include <vector>

#include "calib/core/camera.hpp"
#include "calib/core/rotations.hpp"
#include "calib/task/calibration_task.hpp"
#include "synthetic_scenario.hpp"
#include "task_checks.hpp"

namespace calib {
namespace {

using test::Event;
using test::Scenario;
using test::StreamOptions;
using R = TaskRejectReason;

constexpr std::uint32_t kMarkerA = 1;   // the pair of Table 3: two opposite corners of the grid
constexpr std::uint32_t kMarkerB = 16;
constexpr double kSigmaRad = 2.4e-5;    // centroid error, ~5 arcsec (Table 3's order)

using test::count;
using test::same_state;

void expect_invariants(const TaskHealth& h) {
  const InputCounters& c = h.centroid;
  EXPECT_EQ(std::accumulate(c.rejected.begin(), c.rejected.end(), 0u), c.rejected_total);
  EXPECT_EQ(c.received, h.centroids_applied + h.centroids_pending + c.rejected_total);
  EXPECT_EQ(std::accumulate(h.core_rejected.begin(), h.core_rejected.end(), 0u), count(c, R::kCoreRejected));
}

// e' P^-1 e of the final estimate against the truth (3 dof).
double nees(const Scenario& sc, const CalibrationEstimate& e) {
  const Vec3 err = rot_log(e.C_EK * sc.C_EK_true.transpose());
  return err.dot(e.P.ldlt().solve(err));
}

class RecoveryTest : public ::testing::Test {
 protected:
  Scenario sc;
  StreamOptions opts;
  std::vector<Event> events;
  RecoveryConfig recovery{};  // the default: on
  double pair_check_gate{MarkerPairCheck{}.gate};

  RecoveryTest() {
    // Only markers 1 and 16 in each image: the pair check sees only an error's component along the pair.
    for (const Event& e : test::make_events(sc, opts)) {
      if (e.kind != Event::Kind::kCentroid || e.c.marker_id == kMarkerA || e.c.marker_id == kMarkerB) {
        events.push_back(e);
      }
    }
  }

  TaskConfig config() const {
    TaskConfig cfg = test::make_config(sc, 1);
    cfg.onboard.observer.alpha = kSigmaRad * kSigmaRad;  // the flight filter's row variance
    cfg.onboard.gate_nis = innovation_gate_for(kFlightGateFalseAlarm);
    cfg.pair_check.noise = PairAngleNoise{kSigmaRad * sc.camera.focal_length_m, 0.0, 0.0, 0.0};
    cfg.pair_check.gate = pair_check_gate;
    cfg.recovery = recovery;
    return cfg;
  }

  std::unique_ptr<CalibrationTask> make() const {
    auto t = std::make_unique<CalibrationTask>();
    EXPECT_EQ(t->init(config()), Status::kOk);
    EXPECT_EQ(t->load_catalogue(sc.markers.data(), static_cast<int>(sc.markers.size())), Status::kOk);
    return t;
  }

  // The first image's centroid of marker A moved 20 sigma perpendicular to the
  // pair in the focal plane (drop = true: not sent at all).
  std::vector<Event> with_outlier(bool drop) const {
    std::vector<Event> ev;
    const double t_first = sc.t_c - (opts.n_images - 1) / 2.0 * opts.image_period_s + 0.0437;
    Vec2 b = Vec2::Zero();
    for (const Event& e : events) {
      if (e.kind == Event::Kind::kCentroid && e.t == t_first && e.c.marker_id == kMarkerB) b = Vec2(e.c.x_m, e.c.y_m);
    }
    for (Event e : events) {
      if (e.kind == Event::Kind::kCentroid && e.t == t_first && e.c.marker_id == kMarkerA) {
        if (drop) continue;
        const Vec2 along = (b - Vec2(e.c.x_m, e.c.y_m)).normalized();
        const Vec2 across(-along.y(), along.x());
        const Vec2 p = Vec2(e.c.x_m, e.c.y_m) + 20.0 * kSigmaRad * sc.camera.focal_length_m * across;
        e.c.x_m = p.x();
        e.c.y_m = p.y();
      }
      ev.push_back(e);
    }
    return ev;
  }

  // Runs the pass; before each step, at_tick(task, tick index) (checkpoints).
  template <class AtTick>
  std::unique_ptr<CalibrationTask> run(const std::vector<Event>& ev, AtTick at_tick) const {
    auto task = make();
    std::size_t next = 0;
    for (int i = 0;; ++i) {
      const double T = sc.t_c + opts.t_begin + i * 0.1;
      at_tick(task, i);
      task->begin_tick(T);
      while (next < ev.size() && ev[next].t <= T) test::feed(*task, ev[next++]);
      task->step(T);
      if (T > sc.t_c + opts.t_end + 1.0) break;
    }
    expect_invariants(task->health());
    return task;
  }
  std::unique_ptr<CalibrationTask> run(const std::vector<Event>& ev) const {
    return run(ev, [](std::unique_ptr<CalibrationTask>&, int) {});
  }
};

TEST_F(RecoveryTest, WithoutItAPerpendicularOutlierInTheFirstImageBreaksTheEstimate) {
  recovery.gated_markers = 0;
  const auto task = run(with_outlier(false));
  const TaskHealth& h = task->health();
  EXPECT_EQ(count(h.centroid, R::kInconsistentPair), 0u);  // the pair check cannot see it
  EXPECT_GE(h.core_rejected[static_cast<int>(Status::kInnovationGate)], 4u);  // the good ones after it
  EXPECT_GT(nees(sc, task->estimate()), 16.27);  // chi2(3) 99.9 %
  EXPECT_EQ(h.gated_runs, 0u);
  EXPECT_EQ(h.recovery_log_overflow, 0u);
}

TEST_F(RecoveryTest, APerpendicularOutlierInTheFirstImageIsRolledBack) {
  const auto reference = run(with_outlier(true));
  ASSERT_EQ(reference->health().core_rejected[static_cast<int>(Status::kInnovationGate)], 0u);
  const auto task = run(with_outlier(false));
  const TaskHealth& h = task->health();
  EXPECT_EQ(count(h.centroid, R::kRolledBack), 1u);
  EXPECT_EQ(h.gated_runs, 1u);
  EXPECT_EQ(h.recoveries, 1u);
  EXPECT_EQ(h.recovery_readmitted, 4u);  // the run of gated markers that started it
  EXPECT_EQ(h.recovery_abandoned, 0u);
  EXPECT_EQ(h.core_rejected[static_cast<int>(Status::kInnovationGate)], 0u);
  EXPECT_EQ(h.centroids_applied, reference->health().centroids_applied);
  EXPECT_EQ(task->calibrator().counters().rebuilds, 2u);  // the consensus with it, then without
  // The estimate of the run that never saw the outlier, bit for bit; consistent.
  EXPECT_TRUE(same_state(task->estimate(), reference->estimate()));
  EXPECT_LT(nees(sc, task->estimate()), 16.27);
}

TEST_F(RecoveryTest, NeverFiresOnCleanDataAndChangesNothing) {
  const auto on = run(events);
  recovery.gated_markers = 0;
  const auto off = run(events);
  EXPECT_EQ(on->health().gated_runs, 0u);
  EXPECT_EQ(on->health().core_rejected[static_cast<int>(Status::kInnovationGate)], 0u);
  EXPECT_TRUE(same_state(on->estimate(), off->estimate()));
  EXPECT_EQ(on->estimate().sequence, off->estimate().sequence);
  EXPECT_EQ(on->calibrator().counters().rebuilds, 0u);
}

// A warm restart at any tick - before the outlier, with a run of gated markers
// under way, after the recovery - gives the uninterrupted run's state image.
TEST_F(RecoveryTest, WarmRestartAtAnyTickIsBitIdentical) {
  const std::vector<Event> ev = with_outlier(false);
  const auto straight = run(ev);
  std::printf("task state image %zu bytes, CalibrationTask %zu bytes\n", straight->state_size(), sizeof(CalibrationTask));
  std::vector<std::uint8_t> end(straight->state_size());
  ASSERT_EQ(straight->save_state(end.data(), end.size()), end.size());
  bool seen_run_under_way = false;
  for (int restart_at = 0; restart_at < 700; restart_at += 23) {
    const auto resumed = run(ev, [&](std::unique_ptr<CalibrationTask>& t, int i) {
      if (i != restart_at) return;
      std::vector<std::uint8_t> image(t->state_size());
      ASSERT_EQ(t->save_state(image.data(), image.size()), image.size());
      const TaskHealth& h = t->health();
      seen_run_under_way = seen_run_under_way ||
                           (h.core_rejected[static_cast<int>(Status::kInnovationGate)] > 0 && h.gated_runs == 0);
      auto fresh = std::make_unique<CalibrationTask>();  // never initialised: every field comes from the image
      ASSERT_EQ(fresh->restore_state(image.data(), image.size()), Status::kOk);
      t = std::move(fresh);
    });
    std::vector<std::uint8_t> got(resumed->state_size());
    ASSERT_EQ(resumed->save_state(got.data(), got.size()), got.size());
    EXPECT_EQ(got, end) << "restart at tick " << restart_at;
  }
  EXPECT_TRUE(seen_run_under_way);  // one restart fell inside a run of gated markers
}

// Every marker of every image (16), with 20-sigma outliers (along x) on the
// given (image, marker) pairs; the marker-pair check off, so that the gate sees them.
std::vector<Event> all_markers_with_outliers(const Scenario& sc, const StreamOptions& opts,
                                             const std::vector<std::pair<std::uint32_t, std::uint32_t>>& bad) {
  std::vector<Event> ev = test::make_events(sc, opts);
  for (Event& e : ev) {
    if (e.kind != Event::Kind::kCentroid) continue;
    for (const auto& [image, marker] : bad) {
      if (e.c.image_id == image && e.c.marker_id == marker) e.c.x_m += 20.0 * kSigmaRad * sc.camera.focal_length_m;
    }
  }
  return ev;
}

// Once converged, the gate refuses outliers one by one: gated markers further
// apart than the window start nothing.
TEST_F(RecoveryTest, GatedMarkersFarApartStartNothing) {
  pair_check_gate = 0.0;
  const auto ev = all_markers_with_outliers(sc, opts, {{4, 3}, {5, 7}, {6, 10}, {7, 14}});
  const auto on = run(ev);
  recovery.gated_markers = 0;
  const auto off = run(ev);
  EXPECT_EQ(on->health().core_rejected[static_cast<int>(Status::kInnovationGate)], 4u);
  EXPECT_EQ(on->health().gated_runs, 0u);
  EXPECT_TRUE(same_state(on->estimate(), off->estimate()));
}

// Gated markers close together start a recovery; when they are the wrong ones
// the consensus drops them all, and the estimate is the one without the recovery.
TEST_F(RecoveryTest, ARecoveryThatFindsTheGatedMarkersWrongChangesNothing) {
  pair_check_gate = 0.0;
  const auto ev = all_markers_with_outliers(sc, opts, {{5, 2}, {5, 3}, {5, 6}, {5, 7}});
  const auto on = run(ev);
  recovery.gated_markers = 0;
  const auto off = run(ev);
  const TaskHealth& h = on->health();
  EXPECT_EQ(h.gated_runs, 1u);
  EXPECT_EQ(h.recoveries, 0u);
  EXPECT_EQ(h.recovery_readmitted, 0u);
  EXPECT_EQ(count(h.centroid, R::kRolledBack), 0u);
  EXPECT_EQ(h.core_rejected[static_cast<int>(Status::kInnovationGate)], 4u);
  EXPECT_EQ(on->calibrator().counters().rebuilds, 5u);  // the consensus with 4, 3, 2, 1, 0 of them
  EXPECT_TRUE(same_state(on->estimate(), off->estimate()));
}

TEST_F(RecoveryTest, AFullLogIsCountedAndChangesNothing) {
  // All 16 markers of 9 images: 144 applied, 16 more than the log holds.
  opts.n_images = 9;
  const std::vector<Event> all = test::make_events(sc, opts);
  const auto on = run(all);
  recovery.gated_markers = 0;
  const auto off = run(all);
  const std::uint32_t applied = on->health().centroids_applied;
  ASSERT_GT(applied, static_cast<std::uint32_t>(kRecoveryLogCapacity));
  EXPECT_EQ(on->health().recovery_log_overflow, applied - kRecoveryLogCapacity);
  EXPECT_EQ(off->health().recovery_log_overflow, 0u);  // off: nothing logged
  EXPECT_TRUE(same_state(on->estimate(), off->estimate()));
}

TEST_F(RecoveryTest, ConfigurationIsRangeChecked) {
  TaskConfig cfg = config();
  EXPECT_EQ(TaskConfig{}.recovery.gated_markers, 4);  // on by default
  CalibrationTask task;
  for (const int k : {-1, kMaxGatedMarkers + 1}) {
    cfg.recovery.gated_markers = k;
    EXPECT_EQ(task.init(cfg), Status::kBadParameter) << k;
  }
  for (const int k : {0, 1, kMaxGatedMarkers}) {
    cfg.recovery.gated_markers = k;
    EXPECT_EQ(task.init(cfg), Status::kOk) << k;
  }
}

}  // namespace
}  // namespace calib
