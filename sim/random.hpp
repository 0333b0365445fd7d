#pragma once
// Seeded, portable random numbers. std::mt19937_64's output sequence is fixed by
// the C++ standard; the distributions of <random> are not (libstdc++ and libc++
// give different normals), so the conversions to uniform and Gaussian variates
// are written here.
#include <cmath>
#include <cstdint>
#include <random>

namespace calib::sim {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}

  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  // Standard normal by the Box-Muller transform (no cached pair: each call
  // consumes exactly two engine outputs, which keeps streams easy to reason about).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
  }
  double normal(double sigma) { return sigma * normal(); }

  std::uint64_t next_u64() { return engine_(); }

  // An independent stream for variant k of a run seeded with `seed`: results of
  // a Monte Carlo then do not depend on how variants are spread over threads.
  static Rng for_variant(std::uint64_t seed, std::uint64_t k) {
    // splitmix64 of (seed, k) decorrelates neighbouring seeds.
    std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (k + 1);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return Rng(z ^ (z >> 31));
  }

 private:
  std::mt19937_64 engine_;
};

}  // namespace calib::sim
