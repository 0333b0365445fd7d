// The task's health carries the core's counters: an iteration cap the first
// marker cannot meet (a 15-arcmin error, cap 2) is reported as core_unconverged.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "calib/task/calibration_task.hpp"
#include "synthetic_scenario.hpp"

namespace calib {
namespace {

TEST(TaskCounters, UnconvergedUpdatesReachTheHealth) {
  const test::Scenario sc;
  const test::StreamOptions opts;
  const auto events = test::make_events(sc, opts);
  auto run = [&](int max_iterations) {
    auto task = std::make_unique<CalibrationTask>();
    TaskConfig cfg = test::make_config(sc, 1);
    cfg.onboard.max_iterations = max_iterations;
    EXPECT_EQ(task->init(cfg), Status::kOk);
    EXPECT_EQ(task->load_catalogue(sc.markers.data(), static_cast<int>(sc.markers.size())), Status::kOk);
    test::run_in_order(*task, events, sc.t_c + opts.t_begin, sc.t_c + opts.t_end + 1.0, 0.1);
    return task;
  };
  // Cap 2: the first update moves ~4e-3 rad, its second pass still ~2e-5 rad.
  const auto capped = run(2);
  EXPECT_GT(capped->health().centroids_applied, 50u);
  EXPECT_GE(capped->calibrator().counters().unconverged, 1u);
  EXPECT_EQ(capped->health().core_unconverged, capped->calibrator().counters().unconverged);
  // The default cap converges every time.
  const auto free = run(8);
  EXPECT_EQ(free->calibrator().counters().unconverged, 0u);
  EXPECT_EQ(free->health().core_unconverged, 0u);
}

// fsw/task/README.md: out of order means EARLIER than the last accepted sample
// of the same sensor; a sample at the same time is not (two trackers' clocks,
// a repeated GPS epoch, the markers of one image).
TEST(TaskCounters, EqualTimeStampsAreNotOutOfOrder) {
  const test::Scenario sc;
  CalibrationTask task;
  ASSERT_EQ(task.init(test::make_config(sc, 1)), Status::kOk);
  ASSERT_EQ(task.load_catalogue(sc.markers.data(), static_cast<int>(sc.markers.size())), Status::kOk);
  StarTrackerSample s;
  s.t_s = sc.t_c;
  s.q_IE = sc.q_IE(sc.t_c);
  EXPECT_EQ(task.on_input(s), TaskRejectReason::kNone);
  EXPECT_EQ(task.on_input(s), TaskRejectReason::kNone);
  s.t_s = sc.t_c - 0.1;
  EXPECT_EQ(task.on_input(s), TaskRejectReason::kOutOfOrder);
  GpsFix g;
  g.t_s = sc.t_c;
  g.R_J = sc.R_J(sc.t_c);
  g.V_J = sc.V_J(sc.t_c);
  EXPECT_EQ(task.on_input(g), TaskRejectReason::kNone);
  EXPECT_EQ(task.on_input(g), TaskRejectReason::kNone);
  g.t_s = sc.t_c - 1.0;
  EXPECT_EQ(task.on_input(g), TaskRejectReason::kOutOfOrder);
  const TaskHealth& h = task.health();
  EXPECT_EQ(h.star_tracker.accepted, 2u);
  EXPECT_EQ(h.gps.accepted, 2u);
  EXPECT_EQ(h.star_tracker.rejected[static_cast<int>(TaskRejectReason::kOutOfOrder)], 1u);
  EXPECT_EQ(h.gps.rejected[static_cast<int>(TaskRejectReason::kOutOfOrder)], 1u);
}

// GPS plausibility (TaskConfig::gps_max_jump_m): a fix 1 km off is refused,
// so is the fix after it (compared with the wild one), and the stream goes on;
// the run's result is the clean run's.
TEST(TaskCounters, AWildGpsFixIsRefusedAndDoesNotBlockItsStream) {
  const test::Scenario sc;
  const test::StreamOptions opts;
  const auto clean = test::make_events(sc, opts);
  auto wild = clean;
  int gps_seen = 0;
  std::uint32_t gps_total = 0;
  for (auto& e : wild) {
    if (e.kind != test::Event::Kind::kGps) continue;
    ++gps_total;
    if (++gps_seen == 20) e.gps.R_J.x() += 1000.0;
  }
  auto run = [&](const std::vector<test::Event>& events, double max_jump_m) {
    auto task = std::make_unique<CalibrationTask>();
    TaskConfig cfg = test::make_config(sc, 1);
    cfg.gps_max_jump_m = max_jump_m;
    EXPECT_EQ(task->init(cfg), Status::kOk);
    EXPECT_EQ(task->load_catalogue(sc.markers.data(), static_cast<int>(sc.markers.size())), Status::kOk);
    test::run_in_order(*task, events, sc.t_c + opts.t_begin, sc.t_c + opts.t_end + 1.0, 0.1);
    return task;
  };
  const auto reference = run(clean, 100.0);
  EXPECT_EQ(reference->health().gps.rejected_total, 0u);  // the synthetic orbit is within the bound
  const auto checked = run(wild, 100.0);
  const InputCounters& g = checked->health().gps;
  EXPECT_EQ(g.received, gps_total);
  EXPECT_EQ(g.rejected[static_cast<int>(TaskRejectReason::kImplausible)], 2u);
  EXPECT_EQ(g.rejected_total, 2u);
  EXPECT_EQ(g.accepted, gps_total - 2u);
  EXPECT_EQ(checked->estimate().accepted, reference->estimate().accepted);
  EXPECT_LT((checked->estimate().theta_hat - reference->estimate().theta_hat).norm(), 1e-9);
  // Without the check the wild fix is taken.
  const auto unchecked = run(wild, 0.0);
  EXPECT_EQ(unchecked->health().gps.rejected_total, 0u);
}

}  // namespace
}  // namespace calib
