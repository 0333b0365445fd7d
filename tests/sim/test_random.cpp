#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "calib/sim/random.hpp"

using calib::sim::Rng;

TEST(Rng, EngineIsTheStandardMt19937_64) {
  // The C++ standard fixes this value ([rand.predef]); it pins the engine and its default seed.
  Rng rng(std::mt19937_64::default_seed);
  std::uint64_t x = 0;
  for (int i = 0; i < 10000; ++i) x = rng.next_u64();
  EXPECT_EQ(x, 9981545732273789042ull);
}

TEST(Rng, SameSeedSameNumbers) {
  Rng a(12345), b(12345), c(12346);
  bool all_equal_c = true;
  for (int i = 0; i < 1000; ++i) {
    const double x = a.normal();
    EXPECT_EQ(x, b.normal());
    all_equal_c = all_equal_c && (x == c.normal());
  }
  EXPECT_FALSE(all_equal_c);
}

TEST(Rng, ForVariantIsDeterministicAndDistinct) {
  Rng a = Rng::for_variant(7, 3), b = Rng::for_variant(7, 3);
  Rng c = Rng::for_variant(7, 4), d = Rng::for_variant(8, 3);
  const std::uint64_t x = a.next_u64();
  EXPECT_EQ(x, b.next_u64());
  EXPECT_NE(x, c.next_u64());
  EXPECT_NE(x, d.next_u64());
}

TEST(Rng, UniformMomentsWithinFourSigma) {
  Rng rng(1);
  const int n = 200000;
  double s = 0.0, s2 = 0.0, lo = 1.0, hi = 0.0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    s += u;
    s2 += u * u;
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  EXPECT_GE(lo, 0.0);
  EXPECT_LT(hi, 1.0);
  const double mean = s / n, var = s2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.5, 4.0 * std::sqrt(1.0 / 12.0 / n));
  // Var of (u - 1/2)^2 is 1/180 for a uniform on [0, 1).
  EXPECT_NEAR(var, 1.0 / 12.0, 4.0 * std::sqrt(1.0 / 180.0 / n));
  Rng r2(2);
  for (int i = 0; i < 1000; ++i) {
    const double u = r2.uniform(-9e-6, 9e-6);
    EXPECT_GE(u, -9e-6);
    EXPECT_LT(u, 9e-6);
  }
}

TEST(Rng, NormalMomentsWithinFourSigma) {
  Rng rng(2);
  const int n = 200000;
  double s = 0.0, s2 = 0.0, s4 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double x = rng.normal();
    s += x;
    s2 += x * x;
    s4 += x * x * x * x;
  }
  const double mean = s / n, var = s2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 4.0 / std::sqrt(n));
  EXPECT_NEAR(var, 1.0, 4.0 * std::sqrt(2.0 / n));
  EXPECT_NEAR(s4 / n, 3.0, 4.0 * std::sqrt(96.0 / n));  // Var(x^4) = 105 - 9
  Rng r2(3);
  EXPECT_EQ(r2.normal(0.0), 0.0);
}

TEST(Rng, NormalValuesArePortable) {
  // Golden values of the Box-Muller conversion: a change here changes every
  // Monte Carlo result in the project. Tolerance allows 1-ulp libm differences.
  Rng rng(42);
  const double expected[4] = {-1.0771745442782885, 1.0945198485006107, 1.7947316657951717,
                               -0.91212515564414098};
  for (double e : expected) EXPECT_NEAR(rng.normal(), e, 1e-14 * std::max(1.0, std::abs(e)));
}
