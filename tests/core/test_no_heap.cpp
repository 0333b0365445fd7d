// Counts calls to the global allocation functions of this binary around 10,000
// onboard updates after initialisation: the flight core must make none.
#include <gtest/gtest.h>

#include <cmath>

#include "allocation_counter.hpp"
#include "calib/core/onboard_calibrator.hpp"
#include "synthetic.hpp"

using namespace calib;

TEST(NoHeap, TheCounterSeesAnAllocation) {
  testing_support::start_counting_allocations();
  auto* v = new std::vector<double>(100);
  const long n = testing_support::stop_counting_allocations();
  delete v;
  EXPECT_GE(n, 1);  // at least the vector's buffer (the compiler may merge allocations)
}

TEST(NoHeap, OnboardUpdateDoesNotAllocate) {
  const auto s = synth::make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerArcmin * 10.0);
  std::vector<MarkerObservation> obs;
  for (size_t i = 0; i < s.images.size(); ++i) {
    for (int m = 0; m < 2; ++m) {
      obs.push_back(synth::observation(s, static_cast<int>(i), m));
      obs.back().image_id = static_cast<std::uint32_t>(i + 1);
      obs.back().marker_id = static_cast<std::uint32_t>(m + 1);
    }
  }
  obs[3].x_m = 1.0;  // one rejected input per cycle exercises the error path too

  OnboardConfig c;
  c.camera = s.camera;
  c.P0 = Mat3::Identity() * 1e-4;
  c.observer = FuzzyObserverParams{1e-10, 1e-8, Vec3(1e-4, 1e-4, 4e-4)};
  c.gate_nis = 1e6;
  // Every nuisance on: per-image renewals and marker slots run too.
  c.nuisance = NuisanceModel{Vec3(5, 5, 12) * kRadPerArcsec, 3.0, 0.0025, 0.58};
  OnboardCalibrator cal;
  ASSERT_EQ(cal.init(c), Status::kOk);

  testing_support::start_counting_allocations();
  int ok = 0;
  for (int k = 0; k < 10000; ++k) {
    if (cal.update(obs[static_cast<size_t>(k) % obs.size()]) == Status::kOk) ++ok;
  }
  const long allocations = testing_support::stop_counting_allocations();
  EXPECT_EQ(allocations, 0) << "allocations inside the onboard update";
  EXPECT_GT(ok, 9000);
  EXPECT_GT(cal.counters().rejected_total, 0u);
}

TEST(NoHeap, OnboardUpdateWithMotionStatesDoesNotAllocate) {
  // The harmonic and rate states on (docs/tracking.md section 2), and the
  // published theta(t) and its covariance read after every update.
  const auto s = synth::make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerArcmin * 10.0);
  std::vector<MarkerObservation> obs;
  for (size_t i = 0; i < s.images.size(); ++i) {
    for (int m = 0; m < 2; ++m) {
      obs.push_back(synth::observation(s, static_cast<int>(i), m));
      obs.back().image_id = static_cast<std::uint32_t>(i + 1);
      obs.back().marker_id = static_cast<std::uint32_t>(m + 1);
    }
  }
  OnboardConfig c;
  c.camera = s.camera;
  c.P0 = Mat3::Identity() * 1e-4;
  c.observer = FuzzyObserverParams{1e-10, 1e-10, Vec3::Zero()};
  c.gate_nis = 1e6;
  c.nuisance = NuisanceModel{Vec3(5, 5, 12) * kRadPerArcsec, 3.0, 0.0025, 0.58};
  c.theta_random_walk = Vec3::Constant(1e-17);
  c.motion = MotionModel{5880.0, 0.0, 2, 10.0 * kRadPerArcsec, 1e-10};
  OnboardCalibrator cal;
  ASSERT_EQ(cal.init(c), Status::kOk);

  testing_support::start_counting_allocations();
  int ok = 0;
  double sum = 0.0;
  for (int k = 0; k < 5000; ++k) {
    MarkerObservation o = obs[static_cast<size_t>(k) % obs.size()];
    o.t_s = 7.0 * k;
    if (cal.update(o) == Status::kOk) ++ok;
    sum += cal.covariance().trace() + cal.theta_hat().norm();
  }
  const long allocations = testing_support::stop_counting_allocations();
  EXPECT_EQ(allocations, 0) << "allocations inside the onboard update with motion states";
  EXPECT_GT(ok, 4900);
  EXPECT_TRUE(std::isfinite(sum));
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
