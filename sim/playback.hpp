#pragma once
// The order in which a variant's sensor outputs reach the calibration task, and
// the sim-clock ticks that step it. Both the in-process replay (ground, tests)
// and the DDS sim process use this, so a run over DDS sees exactly what an
// in-process run sees.
//
// Clock: ticks lie on a fixed grid of `period_s`; a tick is emitted only if at
// least one sample falls in (previous grid point, tick], so the long gaps
// between imaging passes cost nothing. A final tick at the last sample time +
// `flush_s` lets the task resolve or time out whatever is still pending.
// At a tick every not-yet-delivered sample with time <= tick is delivered,
// star tracker first, then GPS, then centroids, each in the variant's order.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "calib/sim/variant.hpp"

namespace calib::sim {

inline std::vector<double> tick_times(const VariantData& v, double period_s, double flush_s) {
  std::vector<double> t;
  const auto grid = [&](double ts) { return std::ceil(ts / period_s - 1e-9) * period_s; };
  for (const auto& s : v.star_tracker) t.push_back(grid(s.t_s));
  for (const auto& g : v.gps) t.push_back(grid(g.t_s));
  for (const auto& c : v.centroids) t.push_back(grid(c.t_exposure_s));
  std::sort(t.begin(), t.end());
  t.erase(std::unique(t.begin(), t.end()), t.end());
  if (!t.empty()) t.push_back(grid(t.back() + flush_s));
  return t;
}

// The rig's sim clock: calib-sim ticks every kTickPeriodS, and the final flush
// comes one period after the task's max_wait_s, so everything pending has
// resolved or timed out. The in-process replay and calib-sim both use this.
inline constexpr double kTickPeriodS = 0.25;
inline std::vector<double> rig_tick_times(const VariantData& v, double max_wait_s) {
  return tick_times(v, kTickPeriodS, max_wait_s + kTickPeriodS);
}

struct PlaybackCursor {
  std::size_t star_tracker{0};
  std::size_t gps{0};
  std::size_t centroids{0};
};

// Delivers every sample with time <= tick not delivered yet. The sink has
// overloads for StarTrackerSample, GpsFix and MarkerCentroid.
template <class Sink>
void deliver_until(const VariantData& v, double tick, PlaybackCursor& c, Sink&& sink) {
  while (c.star_tracker < v.star_tracker.size() && v.star_tracker[c.star_tracker].t_s <= tick) {
    sink(v.star_tracker[c.star_tracker++]);
  }
  while (c.gps < v.gps.size() && v.gps[c.gps].t_s <= tick) sink(v.gps[c.gps++]);
  while (c.centroids < v.centroids.size() && v.centroids[c.centroids].t_exposure_s <= tick) {
    sink(v.centroids[c.centroids++]);
  }
}

}  // namespace calib::sim
