// Sensor error statistics the estimators' weights assume, beyond each axis'
// size: independence between the two centroid axes.
#include <gtest/gtest.h>

#include <cmath>

#include "calib/sim/simulator.hpp"

using namespace calib;
using namespace calib::sim;

// The reading errors of x and y are independent U(-h, h): their sample
// correlation over N centroids is zero within 3.5 / sqrt(N) (its standard
// deviation is 1/sqrt(N) for independent variates).
TEST(SensorStatistics, CentroidReadingErrorsOfTheTwoAxesAreUncorrelated) {
  ScenarioConfig cfg = noise_free(ScenarioConfig{});
  const VariantData exact = Simulator(cfg).run_variant(4, 4);
  cfg.camera.reading_error_halfwidth_m = 9e-6;
  const VariantData v = Simulator(cfg).run_variant(4, 4);
  ASSERT_EQ(v.centroids.size(), exact.centroids.size());
  double sxx = 0.0, syy = 0.0, sxy = 0.0;
  for (std::size_t i = 0; i < v.centroids.size(); ++i) {
    const double dx = v.centroids[i].x_m - exact.centroids[i].x_m;
    const double dy = v.centroids[i].y_m - exact.centroids[i].y_m;
    sxx += dx * dx;
    syy += dy * dy;
    sxy += dx * dy;
  }
  const double n = static_cast<double>(v.centroids.size());
  ASSERT_GT(n, 100.0);
  EXPECT_LT(std::abs(sxy / std::sqrt(sxx * syy)), 3.5 / std::sqrt(n));
}
