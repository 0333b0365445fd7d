// End-to-end on a synthetic, noise-free pass (tests/task/synthetic_scenario.hpp)
// and the determinism of the task's processing order.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>
#include <vector>

#include "calib/core/rotations.hpp"
#include "synthetic_scenario.hpp"
#include "calib/task/calibration_task.hpp"

namespace calib {
namespace {

using test::Event;
using test::Scenario;
using test::StreamOptions;

// The task is ~150 kB: keep it off the test's stack.
std::unique_ptr<CalibrationTask> make_task(const Scenario& sc, int n_trackers) {
  auto task = std::make_unique<CalibrationTask>();
  EXPECT_EQ(task->init(test::make_config(sc, n_trackers)), Status::kOk);
  EXPECT_EQ(task->load_catalogue(sc.markers.data(), static_cast<int>(sc.markers.size())), Status::kOk);
  return task;
}

bool same_bits(const CalibrationEstimate& a, const CalibrationEstimate& b) {
  return std::memcmp(a.theta_hat.data(), b.theta_hat.data(), sizeof(Vec3)) == 0 &&
         std::memcmp(a.C_EK.data(), b.C_EK.data(), sizeof(Mat3)) == 0 &&
         std::memcmp(a.P.data(), b.P.data(), sizeof(Mat3)) == 0 && a.t_s == b.t_s &&
         a.accepted == b.accepted && a.rejected == b.rejected &&
         a.markers_processed == b.markers_processed;
}

Vec3 residual_arcsec(const Scenario& sc, const CalibrationEstimate& e) {
  return rotation_difference(sc.C_EK_true, e.C_EK) * kArcsecPerRad;
}

class EndToEnd : public ::testing::TestWithParam<int> {};

TEST_P(EndToEnd, RecoversThetaFromNoiseFreePass) {
  const int n_trackers = GetParam();
  Scenario sc;
  StreamOptions o;
  o.n_trackers = n_trackers;
  const std::vector<Event> ev = test::make_events(sc, o);
  const auto n_centroids = std::count_if(ev.begin(), ev.end(),
                                         [](const Event& e) { return e.kind == Event::Kind::kCentroid; });
  ASSERT_EQ(n_centroids, 7 * 16);  // every marker of every image on the detector

  auto task = make_task(sc, n_trackers);
  test::run_in_order(*task, ev, sc.t_c + o.t_begin, sc.t_c + o.t_end + 1.0, 0.1);

  const TaskHealth& h = task->health();
  EXPECT_EQ(h.centroid.received, 112u);
  EXPECT_EQ(h.centroids_applied, 112u) << "rejected " << h.centroid.rejected_total;
  EXPECT_EQ(h.centroid.rejected_total, 0u);
  EXPECT_EQ(h.star_tracker.rejected_total, 0u);
  EXPECT_EQ(h.gps.rejected_total, 0u);
  EXPECT_EQ(h.centroids_pending, 0u);
  EXPECT_EQ(h.core_unconverged, 0u);

  const CalibrationEstimate& e = task->estimate();
  EXPECT_EQ(e.accepted, 112u);
  EXPECT_EQ(e.markers_processed, 112u);
  EXPECT_EQ(e.sequence, 7u);  // one snapshot per image (one tick resolves each image)
  const Vec3 res = residual_arcsec(sc, e);
  std::printf("theta_true [arcsec] %.3f %.3f %.3f, residual [arcsec] %.3g %.3g %.3g\n",
              sc.theta_true.x() * kArcsecPerRad, sc.theta_true.y() * kArcsecPerRad,
              sc.theta_true.z() * kArcsecPerRad, res.x(), res.y(), res.z());
  EXPECT_LT(res.cwiseAbs().maxCoeff(), 1e-3);
  // theta_hat reported as rot_log(C_EK C*^T) with C* = E3.
  EXPECT_LT((e.theta_hat - sc.theta_true).cwiseAbs().maxCoeff() * kArcsecPerRad, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Trackers, EndToEnd, ::testing::Values(1, 3));

// Arrival order within the ordering rules: per-sensor streams stay in time
// order, but the streams are interleaved at random, the markers of one image
// arrive in a random order, and samples may arrive ahead of the tick that uses
// them. The estimate must be bit-identical.
std::vector<Event> shuffle_within_rules(const std::vector<Event>& ev, std::uint32_t seed) {
  std::mt19937 rng(seed);
  // Streams: trackers by id, GPS, centroids (centroids of one image shuffled).
  std::vector<std::vector<Event>> streams(8);  // 0..5 trackers, 6 GPS, 7 centroids
  std::vector<Event> centroids;
  for (const Event& e : ev) {
    if (e.kind == Event::Kind::kTracker) streams[e.st.tracker_id].push_back(e);
    if (e.kind == Event::Kind::kGps) streams[6].push_back(e);
    if (e.kind == Event::Kind::kCentroid) centroids.push_back(e);
  }
  for (std::size_t i = 0; i < centroids.size();) {
    std::size_t j = i;
    while (j < centroids.size() && centroids[j].c.image_id == centroids[i].c.image_id) ++j;
    std::shuffle(centroids.begin() + static_cast<long>(i), centroids.begin() + static_cast<long>(j), rng);
    i = j;
  }
  streams[7] = centroids;
  // Random merge, each stream picked with probability proportional to what it
  // has left, so the streams stay roughly level in time (as they would on a bus).
  std::vector<std::size_t> pos(streams.size(), 0);
  std::vector<Event> out;
  while (out.size() < ev.size()) {
    std::size_t left = ev.size() - out.size();
    std::size_t r = rng() % left;
    std::size_t s = 0;
    while (r >= streams[s].size() - pos[s]) {
      r -= streams[s].size() - pos[s];
      ++s;
    }
    out.push_back(streams[s][pos[s]++]);
  }
  return out;
}

// Delivers `order` (an arrival order) so that everything stamped <= T has
// arrived before step(T), the contract the sim and the DDS layer keep.
void run_arrival_order(CalibrationTask& task, const std::vector<Event>& order, double t0, double t1,
                       double tick, double lookahead) {
  // Deliver the longest prefix of `order` whose events are all stamped <= T +
  // lookahead, plus, to honour the contract, any further events up to the last
  // one stamped <= T (those may carry a later stamp: they arrive early).
  std::size_t next = 0;
  for (int i = 0;; ++i) {
    const double T = t0 + i * tick;
    std::size_t last_needed = next;
    for (std::size_t k = next; k < order.size(); ++k) {
      if (order[k].t <= T) last_needed = k + 1;
    }
    while (next < order.size() && (next < last_needed || order[next].t <= T + lookahead)) {
      test::feed(task, order[next++]);
    }
    task.step(T);
    if (T > t1) break;
  }
}

TEST(Determinism, ArrivalOrderDoesNotChangeTheEstimate) {
  Scenario sc;
  StreamOptions o;
  o.n_trackers = 3;
  const std::vector<Event> ev = test::make_events(sc, o);
  const double t0 = sc.t_c + o.t_begin;
  const double t1 = sc.t_c + o.t_end + 1.0;

  auto ref = make_task(sc, 3);
  test::run_in_order(*ref, ev, t0, t1, 0.1);
  ASSERT_EQ(ref->health().centroids_applied, 112u);

  for (std::uint32_t seed : {1u, 2u, 3u}) {
    for (double lookahead : {0.0, 0.35, 3.0}) {
      const std::vector<Event> order = shuffle_within_rules(ev, seed);
      auto task = make_task(sc, 3);
      run_arrival_order(*task, order, t0, t1, 0.1, lookahead);
      EXPECT_EQ(task->health().centroids_applied, 112u) << seed << " " << lookahead;
      EXPECT_EQ(task->health().centroid.rejected_total, 0u);
      EXPECT_EQ(task->health().star_tracker.rejected_total, 0u);
      EXPECT_TRUE(same_bits(task->estimate(), ref->estimate())) << "seed " << seed << " lookahead " << lookahead;
    }
  }
}

// Each centroid is processed in key order with sensor data that depends only
// on the sample times, so (short of timeouts) the tick rate does not matter either.
TEST(Determinism, TickRateDoesNotChangeTheEstimate) {
  Scenario sc;
  StreamOptions o;
  o.n_trackers = 2;
  const std::vector<Event> ev = test::make_events(sc, o);
  const double t0 = sc.t_c + o.t_begin;
  const double t1 = sc.t_c + o.t_end + 1.0;
  auto ref = make_task(sc, 2);
  test::run_in_order(*ref, ev, t0, t1, 0.1);
  for (double tick : {0.05, 0.25, 1.0, 4.0}) {
    auto task = make_task(sc, 2);
    test::run_in_order(*task, ev, t0, t1, tick);
    EXPECT_EQ(task->health().centroids_applied, 112u) << tick;
    EXPECT_TRUE(same_bits(task->estimate(), ref->estimate())) << "tick " << tick;
  }
}

}  // namespace
}  // namespace calib
