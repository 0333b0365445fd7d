// CalibrationTask: configuration, input checks, every rejection reason counted
// (and leaving the estimate unchanged), processing order, tick rules, buffers.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <numeric>
#include <string>
#include <type_traits>
#include <vector>

#include "calib/core/rotations.hpp"
#include "synthetic_scenario.hpp"
#include "task_checks.hpp"
#include "calib/task/calibration_task.hpp"

namespace calib {
namespace {

using test::Event;
using test::Scenario;
using test::StreamOptions;
using R = TaskRejectReason;

using test::count;
using test::same_state;

void expect_health_invariants(const TaskHealth& h) {
  for (const InputCounters* c : {&h.star_tracker, &h.gps, &h.centroid}) {
    const std::uint32_t sum = std::accumulate(c->rejected.begin(), c->rejected.end(), 0u);
    EXPECT_EQ(sum, c->rejected_total);
    EXPECT_EQ(c->rejected[static_cast<int>(R::kNone)], 0u);
    EXPECT_EQ(c->rejected[static_cast<int>(R::kNoSampleYet)], 0u);  // never a rejection
  }
  EXPECT_EQ(h.star_tracker.received, h.star_tracker.accepted + h.star_tracker.rejected_total);
  EXPECT_EQ(h.gps.received, h.gps.accepted + h.gps.rejected_total);
  EXPECT_EQ(h.centroid.received, h.centroids_applied + h.centroids_pending + h.centroid.rejected_total);
  const std::uint32_t core = std::accumulate(h.core_rejected.begin(), h.core_rejected.end(), 0u);
  EXPECT_EQ(core, count(h.centroid, R::kCoreRejected));
}

class TaskTest : public ::testing::Test {
 protected:
  Scenario sc;
  StreamOptions opts;
  MarkerPairCheck pair_check{};  // the flight default gate, a noise-free specification

  std::unique_ptr<CalibrationTask> make(int n_trackers = 1, double gate_nis = 0.0,
                                        const std::vector<CatalogueEntry>* cat = nullptr) {
    auto t = std::make_unique<CalibrationTask>();
    TaskConfig cfg = test::make_config(sc, n_trackers);
    cfg.onboard.gate_nis = gate_nis;
    cfg.pair_check = pair_check;
    EXPECT_EQ(t->init(cfg), Status::kOk);
    const auto& m = cat ? *cat : sc.markers;
    EXPECT_EQ(t->load_catalogue(m.data(), static_cast<int>(m.size())), Status::kOk);
    return t;
  }

  // Runs the whole pass, calling inject(task, T) before each step(T).
  template <class Inject>
  std::unique_ptr<CalibrationTask> run(const std::vector<Event>& ev, Inject inject, int n_trackers = 1,
                                       double gate_nis = 0.0,
                                       const std::vector<CatalogueEntry>* cat = nullptr) {
    auto task = make(n_trackers, gate_nis, cat);
    std::size_t next = 0;
    for (int i = 0;; ++i) {
      const double T = sc.t_c + opts.t_begin + i * 0.1;
      task->begin_tick(T);
      while (next < ev.size() && ev[next].t <= T) test::feed(*task, ev[next++]);
      inject(*task, T);
      task->step(T);
      if (T > sc.t_c + opts.t_end + 1.0) break;
    }
    expect_health_invariants(task->health());
    return task;
  }
  std::unique_ptr<CalibrationTask> run(const std::vector<Event>& ev) {
    return run(ev, [](CalibrationTask&, double) {});
  }

  StarTrackerSample st(double t, std::uint8_t id = 0) const {
    StarTrackerSample s;
    s.t_s = t;
    s.q_IE = sc.q_IE(t);
    s.tracker_id = id;
    return s;
  }
  GpsFix gps(double t) const {
    GpsFix g;
    g.t_s = t;
    g.R_J = sc.R_J(t);
    g.V_J = sc.V_J(t);
    return g;
  }
  // A centroid at the detector centre (geometry irrelevant).
  static MarkerCentroid raw_cen(double t, std::uint32_t image, std::uint32_t marker) {
    MarkerCentroid c;
    c.t_exposure_s = t;
    c.image_id = image;
    c.marker_id = marker;
    return c;
  }
  MarkerCentroid cen(double t, std::uint32_t image, std::uint32_t marker) const {
    MarkerCentroid c;
    EXPECT_TRUE(sc.centroid(t, image, sc.markers[marker - 1], c));
    return c;
  }
};

// ---------------------------------------------------------------------------
// Configuration and state machine

TEST_F(TaskTest, InitValidatesAndLeavesStateOnError) {
  CalibrationTask task;
  EXPECT_EQ(task.state(), TaskState::kUninitialised);
  TaskConfig cfg = test::make_config(sc, 1);
  TaskConfig bad = cfg;
  bad.num_trackers = 0;
  EXPECT_EQ(task.init(bad), Status::kBadParameter);
  bad.num_trackers = kMaxTrackers + 1;
  EXPECT_EQ(task.init(bad), Status::kBadParameter);
  bad = cfg;
  bad.max_wait_s = NAN;
  EXPECT_EQ(task.init(bad), Status::kNonFinite);
  bad.max_wait_s = -1.0;
  EXPECT_EQ(task.init(bad), Status::kBadParameter);
  bad = cfg;
  bad.max_lead_s = 0.0;
  EXPECT_EQ(task.init(bad), Status::kBadParameter);
  bad = cfg;
  bad.interpolation.max_tracker_gap_s = 0.0;
  EXPECT_EQ(task.init(bad), Status::kBadParameter);
  bad = cfg;
  bad.onboard.P0(0, 0) = -1.0;
  EXPECT_EQ(task.init(bad), Status::kBadParameter);
  bad = cfg;
  bad.eop.ut1_minus_utc_s = NAN;
  EXPECT_EQ(task.init(bad), Status::kNonFinite);
  EXPECT_EQ(task.state(), TaskState::kUninitialised);

  // Before init every input and tick is refused, and counted.
  EXPECT_EQ(task.on_input(st(1000.0)), R::kNotInitialised);
  EXPECT_EQ(task.on_input(gps(1000.0)), R::kNotInitialised);
  EXPECT_EQ(task.on_input(MarkerCentroid{}), R::kNotInitialised);
  EXPECT_EQ(task.step(1000.0), Status::kNotInitialised);
  EXPECT_EQ(task.load_catalogue(sc.markers.data(), 16), Status::kNotInitialised);
  EXPECT_EQ(count(task.health().star_tracker, R::kNotInitialised), 1u);
  EXPECT_EQ(count(task.health().gps, R::kNotInitialised), 1u);
  EXPECT_EQ(count(task.health().centroid, R::kNotInitialised), 1u);
  EXPECT_EQ(task.health().ticks_rejected, 1u);

  ASSERT_EQ(task.init(cfg), Status::kOk);
  EXPECT_EQ(task.state(), TaskState::kAwaitingCatalogue);
  EXPECT_EQ(task.sequence(), 0u);
  EXPECT_FALSE(task.has_new_estimate());
  EXPECT_EQ(task.estimate().C_EK, cfg.onboard.C_EK_model);
  EXPECT_EQ(task.estimate().P, cfg.onboard.P0);
  // A failing re-init leaves the running task alone.
  bad = cfg;
  bad.num_trackers = 0;
  EXPECT_EQ(task.init(bad), Status::kBadParameter);
  EXPECT_EQ(task.state(), TaskState::kAwaitingCatalogue);
  EXPECT_EQ(task.config().num_trackers, 1);
}

TEST_F(TaskTest, CatalogueLoading) {
  auto task = std::make_unique<CalibrationTask>();
  ASSERT_EQ(task->init(test::make_config(sc, 1)), Status::kOk);
  // Without a catalogue every centroid is an unknown marker.
  EXPECT_EQ(task->on_input(cen(980.0, 1, 1)), R::kUnknownMarker);

  EXPECT_EQ(task->load_catalogue(nullptr, 3), Status::kBadParameter);
  EXPECT_EQ(task->load_catalogue(sc.markers.data(), -1), Status::kBadParameter);
  EXPECT_EQ(task->load_catalogue(sc.markers.data(), kMaxCatalogueEntries + 1), Status::kBadParameter);
  std::vector<CatalogueEntry> dup = sc.markers;
  dup[5].marker_id = dup[2].marker_id;
  EXPECT_EQ(task->load_catalogue(dup.data(), 16), Status::kBadParameter);
  std::vector<CatalogueEntry> nan = sc.markers;
  nan[7].r_J.y() = NAN;
  EXPECT_EQ(task->load_catalogue(nan.data(), 16), Status::kNonFinite);
  EXPECT_EQ(task->state(), TaskState::kAwaitingCatalogue);

  // Unsorted input is fine (sorted internally).
  std::vector<CatalogueEntry> rev(sc.markers.rbegin(), sc.markers.rend());
  ASSERT_EQ(task->load_catalogue(rev.data(), 16), Status::kOk);
  EXPECT_EQ(task->state(), TaskState::kRunning);
  EXPECT_EQ(task->health().catalogue_size, 16);
  for (std::uint32_t m = 1; m <= 16; ++m) EXPECT_EQ(task->on_input(cen(980.0, 1, m)), R::kNone);
  // A failed reload keeps the previous catalogue.
  EXPECT_EQ(task->load_catalogue(dup.data(), 16), Status::kBadParameter);
  EXPECT_EQ(task->state(), TaskState::kRunning);
  EXPECT_EQ(task->on_input(cen(980.0, 2, 16)), R::kNone);
}

TEST_F(TaskTest, TickRules) {
  auto task = make();
  EXPECT_EQ(task->step(10.0), Status::kOk);
  EXPECT_EQ(task->step(10.0), Status::kOk);  // equal is fine
  EXPECT_EQ(task->step(9.9), Status::kBadParameter);
  EXPECT_EQ(task->step(NAN), Status::kNonFinite);
  EXPECT_EQ(task->step(INFINITY), Status::kNonFinite);
  EXPECT_EQ(task->health().ticks, 2u);
  EXPECT_EQ(task->health().ticks_rejected, 3u);
  EXPECT_EQ(task->health().last_tick_s, 10.0);
  EXPECT_FALSE(task->has_new_estimate());
}

// ---------------------------------------------------------------------------
// Input rejections: each is counted under its reason, and the run's final
// estimate is bit-identical to the run without the bad input.

TEST_F(TaskTest, InputRejectionsAreCountedAndLeaveTheEstimateUnchanged) {
  const std::vector<Event> ev = test::make_events(sc, opts);
  const auto clean = run(ev);
  ASSERT_EQ(clean->health().centroids_applied, 112u);

  struct Case {
    const char* name;
    R expected;
    int kind;  // 0 tracker, 1 gps, 2 centroid
  };
  // All injected once, shortly after image 1 (t_c - 21) has been applied.
  const double t_inj = sc.t_c - 19.0;
  bool injected = false;
  auto inject_all = [&](CalibrationTask& task, double T) {
    if (injected || T < t_inj) return;
    injected = true;
    StarTrackerSample s = st(T);  // same time as the last delivered sample: allowed
    s.q_IE.coeffs()(2) = NAN;
    EXPECT_EQ(task.on_input(s), R::kNonFinite);
    s = st(T);
    s.q_IE.coeffs() *= 1.0 + 1e-5;
    EXPECT_EQ(task.on_input(s), R::kNonUnitQuaternion);
    s = st(T);
    s.tracker_id = 1;
    EXPECT_EQ(task.on_input(s), R::kBadTrackerId);
    s.tracker_id = 255;
    EXPECT_EQ(task.on_input(s), R::kBadTrackerId);
    EXPECT_EQ(task.on_input(st(T - 5.0)), R::kOutOfOrder);
    EXPECT_EQ(task.on_input(st(T + 1.001)), R::kTooFarAhead);  // max_lead_s 1 s after the announced tick
    EXPECT_EQ(task.on_input(st(T + 80000.0)), R::kTooFarAhead);  // was accepted (one day) and blocked the stream
    s = st(T);
    s.t_s = NAN;
    EXPECT_EQ(task.on_input(s), R::kNonFinite);

    GpsFix g = gps(T);
    g.R_J.z() = INFINITY;
    EXPECT_EQ(task.on_input(g), R::kNonFinite);
    g = gps(T);
    g.V_J.x() = NAN;
    EXPECT_EQ(task.on_input(g), R::kNonFinite);
    EXPECT_EQ(task.on_input(gps(T - 3.0)), R::kOutOfOrder);
    EXPECT_EQ(task.on_input(gps(T + 1e6)), R::kTooFarAhead);

    MarkerCentroid c = cen(T - 0.5, 90, 1);
    c.x_m = NAN;
    EXPECT_EQ(task.on_input(c), R::kNonFinite);
    c = cen(T - 0.5, 90, 1);
    c.x_m = 0.41;  // detector half width 0.4 m
    EXPECT_EQ(task.on_input(c), R::kOffFocalPlane);
    c = cen(T - 0.5, 90, 1);
    c.marker_id = 999;
    EXPECT_EQ(task.on_input(c), R::kUnknownMarker);
    EXPECT_EQ(task.on_input(cen(sc.t_c - 30.0, 91, 2)), R::kOutOfOrder);  // before image 1
    EXPECT_EQ(task.on_input(raw_cen(T + 1e6, 92, 2)), R::kTooFarAhead);
    // Image 1 (exposure t_c - 21 + 0.0437) was resolved: its markers again are
    // late (slot passed) or, for the last one processed (marker 16), a duplicate.
    const double t1 = sc.t_c - 21.0 + 0.0437;
    EXPECT_EQ(task.on_input(cen(t1, 1, 3)), R::kOutOfOrder);
    EXPECT_EQ(task.on_input(cen(t1, 1, 16)), R::kDuplicate);
  };
  const auto dirty = run(ev, inject_all);
  ASSERT_TRUE(injected);
  EXPECT_TRUE(same_state(dirty->estimate(), clean->estimate()));
  EXPECT_EQ(dirty->estimate().sequence, clean->estimate().sequence);
  EXPECT_EQ(dirty->estimate().accepted, 112u);

  const TaskHealth& h = dirty->health();
  EXPECT_EQ(count(h.star_tracker, R::kNonFinite), 2u);
  EXPECT_EQ(count(h.star_tracker, R::kNonUnitQuaternion), 1u);
  EXPECT_EQ(count(h.star_tracker, R::kBadTrackerId), 2u);
  EXPECT_EQ(count(h.star_tracker, R::kOutOfOrder), 1u);
  EXPECT_EQ(count(h.star_tracker, R::kTooFarAhead), 2u);
  EXPECT_EQ(h.star_tracker.rejected_total, 8u);
  EXPECT_EQ(count(h.gps, R::kNonFinite), 2u);
  EXPECT_EQ(count(h.gps, R::kOutOfOrder), 1u);
  EXPECT_EQ(count(h.gps, R::kTooFarAhead), 1u);
  EXPECT_EQ(h.gps.rejected_total, 4u);
  EXPECT_EQ(count(h.centroid, R::kNonFinite), 1u);
  EXPECT_EQ(count(h.centroid, R::kOffFocalPlane), 1u);
  EXPECT_EQ(count(h.centroid, R::kUnknownMarker), 1u);
  EXPECT_EQ(count(h.centroid, R::kOutOfOrder), 2u);
  EXPECT_EQ(count(h.centroid, R::kDuplicate), 1u);
  EXPECT_EQ(count(h.centroid, R::kTooFarAhead), 1u);
  EXPECT_EQ(h.centroid.rejected_total, 7u);
  EXPECT_EQ(h.star_tracker.accepted, clean->health().star_tracker.accepted);
}

TEST_F(TaskTest, DuplicatePendingCentroidIsRejected) {
  auto task = make();
  const MarkerCentroid c = cen(sc.t_c, 5, 7);
  EXPECT_EQ(task->on_input(c), R::kNone);
  EXPECT_EQ(task->on_input(cen(sc.t_c, 5, 2)), R::kNone);  // same image, lower id: fine
  EXPECT_EQ(task->on_input(c), R::kDuplicate);
  EXPECT_EQ(task->health().centroids_pending, 2u);
  EXPECT_EQ(count(task->health().centroid, R::kDuplicate), 1u);
  expect_health_invariants(task->health());
}

TEST_F(TaskTest, BufferFullIsCountedAndFreedByTrimming) {
  auto task = make();
  const double t0 = 900.0;
  for (int i = 0; i < kTrackerBufferCapacity; ++i) {
    ASSERT_EQ(task->on_input(st(t0 + 0.1 * i)), R::kNone);
  }
  EXPECT_EQ(task->on_input(st(t0 + 0.1 * kTrackerBufferCapacity)), R::kBufferFull);
  EXPECT_EQ(task->health().tracker_buffer_fill[0], kTrackerBufferCapacity);
  for (int i = 0; i < kGpsBufferCapacity; ++i) ASSERT_EQ(task->on_input(gps(t0 + i)), R::kNone);
  EXPECT_EQ(task->on_input(gps(t0 + kGpsBufferCapacity)), R::kBufferFull);
  for (int i = 0; i < kMaxPendingCentroids; ++i) {
    ASSERT_EQ(task->on_input(raw_cen(sc.t_c + 100.0, static_cast<std::uint32_t>(i), 1 + i % 16)), R::kNone);
  }
  EXPECT_EQ(task->on_input(raw_cen(sc.t_c + 100.0, 1000, 1)), R::kBufferFull);
  EXPECT_EQ(count(task->health().star_tracker, R::kBufferFull), 1u);
  EXPECT_EQ(count(task->health().gps, R::kBufferFull), 1u);
  EXPECT_EQ(count(task->health().centroid, R::kBufferFull), 1u);
  const CalibrationEstimate before = task->estimate();

  // A tick trims everything older than tick - max_wait (keeping one sample).
  ASSERT_EQ(task->step(t0 + 20.0), Status::kOk);
  EXPECT_EQ(task->health().tracker_buffer_fill[0], kTrackerBufferCapacity - 100);  // kept from t0 + 10
  EXPECT_EQ(task->health().gps_buffer_fill, 64 - 10);
  EXPECT_EQ(task->on_input(st(t0 + 0.1 * kTrackerBufferCapacity)), R::kNone);
  EXPECT_TRUE(same_state(task->estimate(), before));
  EXPECT_EQ(task->sequence(), 0u);
  expect_health_invariants(task->health());
}

// ---------------------------------------------------------------------------
// Rejections at processing time (step): each against the run in which the
// affected centroids are simply absent.

std::vector<Event> without_image(const std::vector<Event>& ev, std::uint32_t image) {
  std::vector<Event> out;
  for (const Event& e : ev) {
    if (e.kind == Event::Kind::kCentroid && e.c.image_id == image) continue;
    out.push_back(e);
  }
  return out;
}

TEST_F(TaskTest, UnbracketableExposureIsRejected) {
  const std::vector<Event> ev = test::make_events(sc, opts);
  const auto clean = run(ev);
  // An exposure 0.5 s before the first sample of every sensor, delivered first.
  bool done = false;
  const auto task = run(ev, [&](CalibrationTask& t, double) {
    if (done) return;
    done = true;
    EXPECT_EQ(t.on_input(cen(sc.t_c + opts.t_begin - 0.5, 77, 1)), R::kNone);
  });
  EXPECT_EQ(count(task->health().centroid, R::kNotBracketed), 1u);
  EXPECT_EQ(task->health().centroid.rejected_total, 1u);
  EXPECT_TRUE(same_state(task->estimate(), clean->estimate()));
}

TEST_F(TaskTest, SampleGapIsRejected) {
  // Tracker dropout of 2 s around image 4 (exposure t_c + 0.0437).
  std::vector<Event> ev;
  for (const Event& e : test::make_events(sc, opts)) {
    if (e.kind == Event::Kind::kTracker && e.t > sc.t_c - 1.0 && e.t < sc.t_c + 1.0) continue;
    ev.push_back(e);
  }
  const auto clean = run(without_image(ev, 4));
  const auto task = run(ev);
  EXPECT_EQ(count(task->health().centroid, R::kSampleGap), 16u);
  EXPECT_EQ(task->health().centroids_applied, 96u);
  EXPECT_TRUE(same_state(task->estimate(), clean->estimate()));
}

TEST_F(TaskTest, TimeoutIsRejected) {
  // GPS stops after t_c + 15: image 7 (t_c + 21) can never be bracketed by GPS
  // and times out max_wait_s after its exposure.
  std::vector<Event> ev;
  for (const Event& e : test::make_events(sc, opts)) {
    if (e.kind == Event::Kind::kGps && e.t > sc.t_c + 15.0) continue;
    ev.push_back(e);
  }
  const auto clean = run(without_image(ev, 7));
  auto task = run(ev);  // runs to the first tick after t_c + 31 > exposure + max_wait
  EXPECT_EQ(count(task->health().centroid, R::kTimedOut), 16u);
  EXPECT_EQ(task->health().centroid.rejected_total, 16u);
  EXPECT_EQ(task->health().centroids_pending, 0u);
  EXPECT_TRUE(same_state(task->estimate(), clean->estimate()));
  expect_health_invariants(task->health());
}

TEST_F(TaskTest, TrackerDisagreementIsRejected) {
  // Two trackers; tracker 1 is off by 3e-3 rad around image 3, so each tracker
  // is 1.5e-3 rad from their mean (> the 1e-3 default).
  opts.n_trackers = 2;
  std::vector<Event> ev = test::make_events(sc, opts);
  for (Event& e : ev) {
    if (e.kind == Event::Kind::kTracker && e.st.tracker_id == 1 && e.t > sc.t_c - 8.0 &&
        e.t < sc.t_c - 6.0) {
      e.st.q_IE = e.st.q_IE * quaternion_from_dcm(rot_exp(Vec3(3e-3, 0.0, 0.0)));
    }
  }
  const auto clean = run(without_image(ev, 3), [](CalibrationTask&, double) {}, 2);
  const auto task = run(ev, [](CalibrationTask&, double) {}, 2);
  EXPECT_EQ(count(task->health().centroid, R::kTrackerDisagreement), 16u);
  EXPECT_TRUE(same_state(task->estimate(), clean->estimate()));
}

TEST_F(TaskTest, UnknownMarkerAfterCatalogueReloadIsRejectedAtStep) {
  auto task = make();
  EXPECT_EQ(task->on_input(cen(sc.t_c, 1, 3)), R::kNone);
  std::vector<CatalogueEntry> smaller(sc.markers.begin() + 3, sc.markers.end());  // drops 1..3
  ASSERT_EQ(task->load_catalogue(smaller.data(), static_cast<int>(smaller.size())), Status::kOk);
  for (double t = sc.t_c - 1.0; t <= sc.t_c + 1.05; t += 0.1) task->on_input(st(t));
  task->on_input(gps(sc.t_c - 1.0));
  task->on_input(gps(sc.t_c + 1.0));
  task->step(sc.t_c + 1.0);
  EXPECT_EQ(count(task->health().centroid, R::kUnknownMarker), 1u);
  EXPECT_EQ(task->sequence(), 0u);  // the calibrator was not called
  expect_health_invariants(task->health());
}

TEST_F(TaskTest, CoreRejectionsAreCountedByStatus) {
  const std::vector<Event> ev = test::make_events(sc, opts);
  // A catalogue entry that coincides with the spacecraft at a GPS fix time:
  // the core finds a zero line of sight (kZeroVector).
  const double t_zero = sc.t_c - 15.0;
  std::vector<CatalogueEntry> cat = sc.markers;
  CatalogueEntry odd;
  odd.marker_id = 500;
  odd.r_J = sc.R_J(t_zero);
  cat.push_back(odd);
  const auto clean = run(ev, [](CalibrationTask&, double) {}, 1, 0.0, &cat);
  bool done = false;
  const auto task = run(
      ev,
      [&](CalibrationTask& t, double T) {
        if (done || T < t_zero - 0.5) return;
        done = true;
        MarkerCentroid c;
        c.image_id = 80;
        c.marker_id = 500;
        c.t_exposure_s = t_zero;
        EXPECT_EQ(t.on_input(c), R::kNone);
      },
      1, 0.0, &cat);
  const TaskHealth& h = task->health();
  EXPECT_EQ(count(h.centroid, R::kCoreRejected), 1u);
  EXPECT_EQ(h.core_rejected[static_cast<int>(Status::kZeroVector)], 1u);
  EXPECT_EQ(task->estimate().rejected, 1u);
  EXPECT_EQ(task->estimate().markers_processed, 113u);
  EXPECT_EQ(task->estimate().sequence, clean->estimate().sequence + 1);  // its own snapshot
  EXPECT_TRUE(same_state(task->estimate(), clean->estimate()));
}

TEST_F(TaskTest, InnovationGateRejectionIsCounted) {
  const std::vector<Event> ev = test::make_events(sc, opts);
  // With alpha = 1e-14 the NIS of a consistent first marker is ~1e3 (the
  // second-order along-line-of-sight residual, see the report); 1e6 passes those.
  const double gate = 1e6;
  pair_check.gate = 0.0;  // the marker-pair check would refuse the outlier first (PairCheck* below)
  const auto clean = run(ev, [](CalibrationTask&, double) {}, 1, gate);
  ASSERT_EQ(clean->health().centroids_applied, 112u);
  bool done = false;
  const auto task = run(
      ev,
      [&](CalibrationTask& t, double T) {
        if (done || T < sc.t_c - 10.0) return;
        done = true;
        MarkerCentroid c = cen(sc.t_c - 10.0, 81, 6);
        c.x_m += 0.01;  // 1.7 mrad outlier
        EXPECT_EQ(t.on_input(c), R::kNone);
      },
      1, gate);
  EXPECT_EQ(task->health().core_rejected[static_cast<int>(Status::kInnovationGate)], 1u);
  EXPECT_TRUE(same_state(task->estimate(), clean->estimate()));
}

// ---------------------------------------------------------------------------
// The marker-pair check (TaskConfig::pair_check)

// The Table 3 specification: the pair angle's sigma is ~5 arcsec for 7 km at 670 km.
PairAngleNoise table3_pair_noise() { return PairAngleNoise{9e-6 / std::sqrt(3.0), 0.0025, 3.0, 1.0 / std::sqrt(3.0)}; }

TEST_F(TaskTest, PairCheckNeverFiresOnCleanData) {
  const std::vector<Event> ev = test::make_events(sc, opts);
  for (const MarkerPairCheck pc : {MarkerPairCheck{}, MarkerPairCheck{MarkerPairCheck{}.gate, table3_pair_noise()}}) {
    pair_check = pc;
    const auto task = run(ev);
    EXPECT_EQ(count(task->health().centroid, R::kInconsistentPair), 0u);
    EXPECT_EQ(task->health().centroids_applied, 112u);
    EXPECT_GT(task->health().marker_pairs_checked, 0u);
  }
}

// An extra image at t_c - 10 s: markers `ids`, marker `bad` (if in ids) 1.7 mrad off.
auto extra_image(const Scenario& sc, std::vector<std::uint32_t> ids, std::uint32_t bad) {
  return [&sc, ids, bad, done = false](CalibrationTask& t, double T) mutable {
    if (done || T < sc.t_c - 10.0) return;
    done = true;
    for (const std::uint32_t id : ids) {
      MarkerCentroid c;
      EXPECT_TRUE(sc.centroid(sc.t_c - 10.0, 81, sc.markers[id - 1], c));
      if (id == bad) c.x_m += 0.01;
      EXPECT_EQ(t.on_input(c), R::kNone);
    }
  };
}

TEST_F(TaskTest, PairCheckRefusesBothMarkersOfADisagreeingPair) {
  pair_check.noise = table3_pair_noise();
  const std::vector<Event> ev = test::make_events(sc, opts);
  const auto clean = run(ev);
  const auto task = run(ev, extra_image(sc, {1, 16}, 1));
  const TaskHealth& h = task->health();
  EXPECT_EQ(count(h.centroid, R::kInconsistentPair), 2u);
  EXPECT_EQ(h.centroids_applied, clean->health().centroids_applied);
  EXPECT_EQ(h.marker_pairs_checked, clean->health().marker_pairs_checked + 1);
  // Refused before any update: the estimate, its snapshot count included, is the clean run's.
  EXPECT_TRUE(same_state(task->estimate(), clean->estimate()));
  EXPECT_EQ(task->estimate().sequence, clean->estimate().sequence);
  EXPECT_EQ(task->estimate().markers_processed, clean->estimate().markers_processed);
  // Marker 1 reported at marker 16's image: the two lines coincide in the
  // camera, not on the ground. Refused the same way.
  bool done = false;
  const auto swapped = run(ev, [&](CalibrationTask& t, double T) {
    if (done || T < sc.t_c - 10.0) return;
    done = true;
    MarkerCentroid c1, c16;
    ASSERT_TRUE(sc.centroid(sc.t_c - 10.0, 81, sc.markers[15], c16));
    c1 = c16;
    c1.marker_id = 1;
    EXPECT_EQ(t.on_input(c1), R::kNone);
    EXPECT_EQ(t.on_input(c16), R::kNone);
  });
  EXPECT_EQ(count(swapped->health().centroid, R::kInconsistentPair), 2u);
  EXPECT_TRUE(same_state(swapped->estimate(), clean->estimate()));
}

TEST_F(TaskTest, PairCheckRefusesOnlyTheMarkerThatDisagreesWithTheOthers) {
  pair_check.noise = table3_pair_noise();
  const std::vector<Event> ev = test::make_events(sc, opts);
  std::vector<std::uint32_t> all(16), without6;
  std::iota(all.begin(), all.end(), 1u);
  for (const std::uint32_t id : all) {
    if (id != 6) without6.push_back(id);
  }
  const auto reference = run(ev, extra_image(sc, without6, 0));
  const auto task = run(ev, extra_image(sc, all, 6));
  EXPECT_EQ(count(task->health().centroid, R::kInconsistentPair), 1u);
  EXPECT_EQ(task->health().centroids_applied, 112u + 15u);
  EXPECT_TRUE(same_state(task->estimate(), reference->estimate()));
  // Three markers, one off: it fails both its pairs, the other pair passes.
  const auto three = run(ev, extra_image(sc, {1, 6, 16}, 6));
  EXPECT_EQ(count(three->health().centroid, R::kInconsistentPair), 1u);
  EXPECT_EQ(three->health().centroids_applied, 112u + 2u);
}

TEST_F(TaskTest, PairCheckOffLetsTheOutlierThrough) {
  pair_check = MarkerPairCheck{0.0, table3_pair_noise()};
  const std::vector<Event> ev = test::make_events(sc, opts);
  const auto clean = run(ev);
  const auto task = run(ev, extra_image(sc, {1, 16}, 1));
  EXPECT_EQ(count(task->health().centroid, R::kInconsistentPair), 0u);
  EXPECT_EQ(task->health().marker_pairs_checked, 0u);
  EXPECT_EQ(task->health().centroids_applied, clean->health().centroids_applied + 2);
  EXPECT_FALSE(same_state(task->estimate(), clean->estimate()));
}

TEST_F(TaskTest, PairCheckConfigurationIsRangeChecked) {
  TaskConfig cfg = test::make_config(sc, 1);
  EXPECT_EQ(cfg.pair_check.gate, pair_gate_for(kFlightGateFalseAlarm));  // on by default
  CalibrationTask task;
  for (const double g : {-1.0, std::nextafter(kMaxPairGate, 2e4)}) {
    cfg.pair_check.gate = g;
    EXPECT_EQ(task.init(cfg), Status::kBadParameter) << g;
  }
  cfg.pair_check.gate = NAN;
  EXPECT_EQ(task.init(cfg), Status::kNonFinite);
  for (const double g : {0.0, kMaxPairGate}) {
    cfg.pair_check.gate = g;
    EXPECT_EQ(task.init(cfg), Status::kOk) << g;
  }
  cfg.pair_check.noise.gps_sigma_m = -1.0;
  EXPECT_EQ(task.init(cfg), Status::kBadParameter);
  cfg.pair_check.noise.gps_sigma_m = INFINITY;
  EXPECT_EQ(task.init(cfg), Status::kNonFinite);
}

// ---------------------------------------------------------------------------
// Processing rules

TEST_F(TaskTest, WaitsForBracketingAndPublishesOnlyOnChange) {
  auto task = make();
  const double t = sc.t_c + 0.0437;
  for (double s = sc.t_c - 1.0; s < t; s += 0.1) ASSERT_EQ(task->on_input(st(s)), R::kNone);
  ASSERT_EQ(task->on_input(gps(sc.t_c - 1.0)), R::kNone);
  ASSERT_EQ(task->on_input(gps(sc.t_c)), R::kNone);
  ASSERT_EQ(task->on_input(cen(t, 1, 16)), R::kNone);
  ASSERT_EQ(task->on_input(cen(t, 1, 1)), R::kNone);
  // A tracker sample after the exposure arrives early (stamped after the tick).
  ASSERT_EQ(task->on_input(st(sc.t_c + 0.1)), R::kNone);

  task->step(t);  // the tracker sample after t is in the future of the tick: wait
  EXPECT_EQ(task->health().centroids_pending, 2u);
  EXPECT_FALSE(task->has_new_estimate());
  task->step(sc.t_c + 0.5);  // trackers bracket, GPS does not yet (next fix at t_c + 1)
  EXPECT_EQ(task->health().centroids_pending, 2u);
  EXPECT_FALSE(task->has_new_estimate());
  ASSERT_EQ(task->on_input(gps(sc.t_c + 1.0)), R::kNone);
  task->step(sc.t_c + 1.0);
  EXPECT_EQ(task->health().centroids_pending, 0u);
  EXPECT_EQ(task->health().centroids_applied, 2u);
  EXPECT_TRUE(task->has_new_estimate());
  EXPECT_EQ(task->sequence(), 1u);
  EXPECT_EQ(task->estimate().t_s, t);
  EXPECT_EQ(task->estimate().tick_s, sc.t_c + 1.0);
  EXPECT_EQ(task->estimate().accepted, 2u);
  // Two noise-free markers at opposite corners determine theta: what is left is
  // the pull of the 34-arcmin prior, (sigma_post/sigma_prior)^2 ~ 1e-7 of theta,
  // and the interpolation error (~1e-9 rad): far below 1e-6 rad (0.2 arcsec).
  EXPECT_LT((task->estimate().theta_hat - sc.theta_true).norm(), 1e-6);
  task->step(sc.t_c + 1.1);
  EXPECT_FALSE(task->has_new_estimate());
  EXPECT_EQ(task->sequence(), 1u);
  expect_health_invariants(task->health());
}

// Within one tick the order is (exposure, image, marker) whatever the arrival.
TEST_F(TaskTest, ProcessingOrderIsByKeyNotArrival) {
  auto make_fed = [&](bool reversed) {
    auto task = make();
    for (double s = sc.t_c - 1.0; s < sc.t_c + 2.0; s += 0.1) task->on_input(st(s));
    for (double s = sc.t_c - 1.0; s < sc.t_c + 2.5; s += 1.0) task->on_input(gps(s));
    std::vector<MarkerCentroid> cs;
    for (std::uint32_t m = 1; m <= 16; ++m) cs.push_back(cen(sc.t_c + 0.3, 2, m));
    if (reversed) std::reverse(cs.begin(), cs.end());
    for (const auto& c : cs) EXPECT_EQ(task->on_input(c), R::kNone);
    task->step(sc.t_c + 2.0);
    return task;
  };
  const auto a = make_fed(false);
  const auto b = make_fed(true);
  EXPECT_EQ(a->health().centroids_applied, 16u);
  EXPECT_TRUE(same_state(a->estimate(), b->estimate()));
}

// Over a long run the buffers stay at rate * max_wait + 1 samples.
TEST_F(TaskTest, BuffersStayBoundedOverALongRun) {
  auto task = make();
  int max_fill = 0;
  int max_gps = 0;
  for (int i = 0; i < 20000; ++i) {  // 2000 s at 10 Hz
    const double t = 100.0 + 0.1 * i;
    StarTrackerSample s;
    s.t_s = t;  // attitude does not matter here
    ASSERT_EQ(task->on_input(s), R::kNone);
    if (i % 10 == 0) {
      GpsFix g;
      g.t_s = t;
      g.R_J = Vec3(7e6, 0, 0);
      ASSERT_EQ(task->on_input(g), R::kNone);
    }
    task->step(t);
    max_fill = std::max(max_fill, task->health().tracker_buffer_fill[0]);
    max_gps = std::max(max_gps, task->health().gps_buffer_fill);
  }
  EXPECT_LE(max_fill, 10 * 10 + 2);
  EXPECT_LE(max_gps, 10 + 2);
  EXPECT_EQ(task->health().star_tracker.rejected_total, 0u);
}

// The input list is the delivery order of docs/dds.md: star tracker, GPS, centroids.
TEST(InputChannels, ListOrderIsTheDeliveryOrder) {
  static_assert(kInputCount == 3);
  static_assert(kInputIndex<StarTrackerSample> == 0 && kInputIndex<GpsFix> == 1 && kInputIndex<MarkerCentroid> == 2);
  static_assert(!InputSample<CatalogueEntry>);
  std::vector<std::string> names;
  for_each_input([&]<class S>(std::type_identity<S>) { names.emplace_back(InputTraits<S>::name); });
  EXPECT_EQ(names, (std::vector<std::string>{"star_tracker", "gps", "centroid"}));
  int visited = 0;
  EXPECT_FALSE(all_inputs([&]<class S>(std::type_identity<S>) { return ++visited < 2; }));
  EXPECT_EQ(visited, 2) << "all_inputs stops at the first false";
}

// Time order is per stream: each tracker is its own, equal times pass.
TEST(InputChannels, OrderIsPerStreamAndAcceptsEqualTimes) {
  InputOrder<StarTrackerSample> order;
  StarTrackerSample a;
  a.t_s = 10.0;
  a.tracker_id = 0;
  StarTrackerSample b = a;
  b.tracker_id = 1;
  b.t_s = 5.0;
  EXPECT_TRUE(order.accepts(a));
  order.advance(a);
  EXPECT_TRUE(order.accepts(b)) << "another tracker's stream";
  order.advance(b);
  EXPECT_TRUE(order.accepts(a)) << "equal time";
  a.t_s = 9.999;
  EXPECT_FALSE(order.accepts(a));
  b.t_s = 4.0;
  EXPECT_FALSE(order.accepts(b));

  InputOrder<MarkerCentroid> cameras;
  MarkerCentroid c;
  c.t_exposure_s = 3.0;
  cameras.advance(c);
  c.t_exposure_s = 2.0;
  EXPECT_FALSE(cameras.accepts(c)) << "the exposure time orders centroids";
}

// Every sample the task is handed is counted under its own input, once.
TEST_F(TaskTest, EveryInputCountsWhatItReceives) {
  const std::vector<Event> ev = test::make_events(sc, opts);
  const auto task = run(ev);
  std::size_t received = 0;
  for_each_input([&]<class S>(std::type_identity<S>) {
    const InputCounters& c = InputTraits<S>::counters(task->health());
    EXPECT_GT(c.received, 0u) << InputTraits<S>::name;
    EXPECT_EQ(c.accepted, c.received) << InputTraits<S>::name;  // a clean pass
    EXPECT_EQ(c.rejected_total, 0u) << InputTraits<S>::name;
    received += c.received;
  });
  EXPECT_EQ(received, ev.size());
}

}  // namespace
}  // namespace calib
