#pragma once
// The median and the tails of per-iteration times, as benchmark counters
// (p50, p90, p99, p99.9, max and the sample count, suffixed with the unit).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <string>
#include <vector>

namespace calib::bench {

inline void tail_counters(benchmark::State& state, std::vector<double> values, const std::string& unit) {
  if (values.empty()) return;
  std::sort(values.begin(), values.end());
  const auto at = [&](double q) {
    return values[std::min(values.size() - 1, static_cast<std::size_t>(q * static_cast<double>(values.size())))];
  };
  state.counters["p50_" + unit] = at(0.50);
  state.counters["p90_" + unit] = at(0.90);
  state.counters["p99_" + unit] = at(0.99);
  state.counters["p999_" + unit] = at(0.999);
  state.counters["max_" + unit] = values.back();
  state.counters["samples"] = static_cast<double>(values.size());
}

}  // namespace calib::bench
