// Zero heap after init: the global allocation functions of this binary are
// replaced by counting ones; 10,000 task steps with a realistic input mix
// (10 Hz tracker, 1 Hz GPS, a 16-marker image every 7 s, and some bad inputs)
// must not call them once. Own executable, because the replacement is global.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <limits>
#include <new>
#include <vector>

#include "allocation_counter.hpp"
#include "calib/core/rotations.hpp"
#include "synthetic_scenario.hpp"
#include "calib/task/calibration_task.hpp"

namespace calib {
namespace {

CalibrationTask g_task;  // static storage, as in the flight process

TEST(NoHeap, TenThousandTaskStepsAfterInit) {
  // Geometry: the spacecraft hovers 670 km above the target (fixed in J) and the
  // camera stares at it, so every image sees all 16 markers however long the run.
  test::Scenario sc;
  const Vec3 R_J = sc.target_J + test::kAltitude * sc.up;
  Mat3 C_JK;
  C_JK.col(2) = sc.up;
  C_JK.col(0) = sc.north;
  C_JK.col(1) = sc.up.cross(sc.north);
  const Mat3 C_JE = C_JK * sc.C_EK_true.transpose();

  constexpr int kSteps = 10000;
  constexpr double kTick = 0.1;
  const double t0 = 100.0;
  // All inputs are generated before counting starts (test data may allocate).
  std::vector<StarTrackerSample> st(kSteps);
  for (int i = 0; i < kSteps; ++i) {
    st[i].t_s = t0 + i * kTick;
    st[i].q_IE = quaternion_from_dcm(itrs_from_gcrs(sc.eop, st[i].t_s).transpose() * C_JE);
  }
  std::vector<MarkerCentroid> image;
  for (const CatalogueEntry& m : sc.markers) {
    const Vec3 e_K = C_JK.transpose() * (R_J - m.r_J).normalized();
    const Result<Vec2> p = project_to_focal_plane(sc.camera, e_K);
    ASSERT_TRUE(p.ok());
    MarkerCentroid c;
    c.marker_id = m.marker_id;
    c.x_m = p.value.x();
    c.y_m = p.value.y();
    image.push_back(c);
  }

  TaskConfig cfg = test::make_config(sc, 1);
  cfg.onboard.observer.alpha = 1e-10;
  cfg.onboard.observer.W = Vec3(1e-3, 1e-3, 4e-3);  // exercise the inflation too
  ASSERT_EQ(g_task.init(cfg), Status::kOk);
  ASSERT_EQ(g_task.load_catalogue(sc.markers.data(), static_cast<int>(sc.markers.size())), Status::kOk);

  testing_support::start_counting_allocations();
  std::uint32_t image_id = 0;
  for (int i = 0; i < kSteps; ++i) {
    const double T = t0 + i * kTick;
    g_task.on_input(st[i]);
    if (i % 10 == 0) {
      GpsFix g;
      g.t_s = T;
      g.R_J = R_J;
      g.V_J = Vec3::Zero();
      g_task.on_input(g);
    }
    if (i % 70 == 35) {  // an exposure between samples
      ++image_id;
      for (MarkerCentroid c : image) {
        c.image_id = image_id;
        c.t_exposure_s = T - 0.05;
        g_task.on_input(c);
      }
    }
    if (i % 500 == 7) {  // bad inputs are rejected without allocating either
      StarTrackerSample bad = st[i];
      bad.q_IE.coeffs()(0) = std::numeric_limits<double>::quiet_NaN();
      g_task.on_input(bad);
      MarkerCentroid unknown = image[0];
      unknown.marker_id = 4242;
      unknown.t_exposure_s = T;
      g_task.on_input(unknown);
    }
    g_task.step(T);
  }
  const long allocations = testing_support::stop_counting_allocations();

  EXPECT_EQ(allocations, 0);
  const TaskHealth& h = g_task.health();
  EXPECT_EQ(h.ticks, static_cast<std::uint32_t>(kSteps));
  EXPECT_GT(h.centroids_applied, 2000u);  // the update path really ran
  EXPECT_EQ(h.centroids_applied + h.centroids_pending, 16u * image_id);
  EXPECT_EQ(h.star_tracker.rejected[static_cast<int>(TaskRejectReason::kNonFinite)], 20u);
  EXPECT_EQ(h.centroid.rejected[static_cast<int>(TaskRejectReason::kUnknownMarker)], 20u);
  // Noise-free data: the error left is the pull of the prior, which for the
  // (iterated, converged) recursive solution is the batch MAP's,
  // theta_true - theta_hat = P P0^-1 theta_true (P the posterior covariance).
  const Vec3 res = rotation_difference(sc.C_EK_true, g_task.estimate().C_EK);
  const Vec3 pull = g_task.estimate().P * cfg.onboard.P0.inverse() * sc.theta_true;
  EXPECT_LT((res - pull).norm(), 0.1 * pull.norm() + 1e-12)
      << "residual " << res.transpose() * kArcsecPerRad << " arcsec, prior pull " << pull.transpose() * kArcsecPerRad;
  EXPECT_LT(res.norm() * kArcsecPerRad, 0.01);
}

// A recovery from a run of gated markers (TaskConfig::recovery) allocates
// nothing either: the pass of tests/task/test_task_recovery.cpp, markers 1 and
// 16, a 20-sigma outlier perpendicular to the pair in the first image.
CalibrationTask g_recovering;

TEST(NoHeap, ARecoveryDoesNotAllocate) {
  const test::Scenario sc;
  const test::StreamOptions opts;
  const double sigma = 2.4e-5;
  std::vector<test::Event> ev;
  for (const test::Event& e : test::make_events(sc, opts)) {
    if (e.kind != test::Event::Kind::kCentroid || e.c.marker_id == 1 || e.c.marker_id == 16) ev.push_back(e);
  }
  // The first image's two centroids: marker 1's moved across the pair.
  test::Event* a = nullptr;
  const test::Event* b = nullptr;
  for (test::Event& e : ev) {
    if (e.kind != test::Event::Kind::kCentroid || e.c.image_id != 1) continue;
    if (e.c.marker_id == 1) {
      a = &e;
    } else {
      b = &e;
    }
  }
  ASSERT_TRUE(a != nullptr && b != nullptr);
  const Vec2 along = (Vec2(b->c.x_m, b->c.y_m) - Vec2(a->c.x_m, a->c.y_m)).normalized();
  a->c.x_m -= 20.0 * sigma * sc.camera.focal_length_m * along.y();
  a->c.y_m += 20.0 * sigma * sc.camera.focal_length_m * along.x();

  TaskConfig cfg = test::make_config(sc, 1);
  cfg.onboard.observer.alpha = sigma * sigma;
  cfg.onboard.gate_nis = innovation_gate_for(kFlightGateFalseAlarm);
  cfg.pair_check.noise = PairAngleNoise{sigma * sc.camera.focal_length_m, 0.0, 0.0, 0.0};
  ASSERT_EQ(g_recovering.init(cfg), Status::kOk);
  ASSERT_EQ(g_recovering.load_catalogue(sc.markers.data(), static_cast<int>(sc.markers.size())), Status::kOk);

  testing_support::start_counting_allocations();
  std::size_t next = 0;
  for (int i = 0; i < 700; ++i) {
    const double T = sc.t_c + opts.t_begin + i * 0.1;
    g_recovering.begin_tick(T);
    while (next < ev.size() && ev[next].t <= T) test::feed(g_recovering, ev[next++]);
    g_recovering.step(T);
  }
  const long allocations = testing_support::stop_counting_allocations();
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(g_recovering.health().recoveries, 1u);  // the recovery really ran
  EXPECT_EQ(g_recovering.health().centroid.rejected[static_cast<int>(TaskRejectReason::kRolledBack)], 1u);
}

}  // namespace
}  // namespace calib

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
