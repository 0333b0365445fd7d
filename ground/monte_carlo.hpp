#pragma once
// Parallel Monte Carlo: variant k is computed by one call fn(k) and stored at
// index k, so the results do not depend on the number of threads or on which
// thread ran which variant (each variant seeds its own random streams).
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "calib/core/types.hpp"

namespace calib::ground {

struct ProgressOptions {
  bool enabled{true};
  std::string label{"variants"};
};

// Calls fn(0..runs-1) on `threads` threads (0 = hardware concurrency). Progress
// lines go to stderr. An exception in any variant stops the run and is rethrown
// with the variant number.
void run_variants(int runs, int threads, const std::function<void(std::uint64_t)>& fn,
                  const ProgressOptions& progress = {});

// The outcomes fn(0..runs-1) (any default-constructible type), by variant number.
template <class Fn>
auto run_monte_carlo(int runs, int threads, const Fn& fn, const ProgressOptions& progress = {}) {
  std::vector<std::invoke_result_t<const Fn&, std::uint64_t>> out(static_cast<std::size_t>(runs > 0 ? runs : 0));
  run_variants(runs, threads, [&](std::uint64_t k) { out[static_cast<std::size_t>(k)] = fn(k); }, progress);
  return out;
}

struct Statistics {
  Vec3 mean{Vec3::Zero()};
  Vec3 std{Vec3::Zero()};  // sample standard deviation (n - 1)
  int n{0};
};

Statistics statistics(const std::vector<Vec3>& samples);

// The samples one outcome field holds: a vector, an optional one (variants
// without it are skipped), or a list (pooled).
inline void append_samples(std::vector<Vec3>& v, const Vec3& x) { v.push_back(x); }
inline void append_samples(std::vector<Vec3>& v, const std::optional<Vec3>& x) {
  if (x) v.push_back(*x);
}
inline void append_samples(std::vector<Vec3>& v, const std::vector<Vec3>& x) { v.insert(v.end(), x.begin(), x.end()); }

// One field of every outcome, in variant order.
template <class Outcome, class Field>
std::vector<Vec3> column(const std::vector<Outcome>& outcomes, Field Outcome::*field) {
  std::vector<Vec3> v;
  for (const Outcome& o : outcomes) append_samples(v, o.*field);
  return v;
}

// Element i of a per-estimator field of every outcome, in variant order.
template <class Outcome, class Field, std::size_t N>
std::vector<Vec3> column(const std::vector<Outcome>& outcomes, std::array<Field, N> Outcome::*field, std::size_t i) {
  std::vector<Vec3> v;
  for (const Outcome& o : outcomes) append_samples(v, (o.*field)[i]);
  return v;
}

}  // namespace calib::ground
