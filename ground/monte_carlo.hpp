#pragma once
// Parallel Monte Carlo: variant k is computed by one call fn(k) and stored at
// index k, so the results do not depend on the number of threads or on which
// thread ran which variant (each variant seeds its own random streams).
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "calib/core/types.hpp"

namespace calib::ground {

// Error vectors of one variant, per method name (arcsec or metres).
using VariantOutcome = std::map<std::string, Vec3>;

struct ProgressOptions {
  bool enabled{true};
  std::string label{"variants"};
};

// Runs fn(0..runs-1) on `threads` threads (0 = hardware concurrency). Progress
// lines go to stderr. An exception in any variant stops the run and is rethrown
// with the variant number.
std::vector<VariantOutcome> run_monte_carlo(int runs, int threads,
                                            const std::function<VariantOutcome(std::uint64_t)>& fn,
                                            const ProgressOptions& progress = {});

struct Statistics {
  Vec3 mean{Vec3::Zero()};
  Vec3 std{Vec3::Zero()};  // sample standard deviation (n - 1)
  int n{0};
};

Statistics statistics(const std::vector<Vec3>& samples);

// Collects one method's vectors from all outcomes (variants that lack it are skipped).
std::vector<Vec3> column(const std::vector<VariantOutcome>& outcomes, const std::string& method);

}  // namespace calib::ground
