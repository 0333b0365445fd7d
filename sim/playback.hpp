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
// the inputs in the order of calib/task/input_channels.hpp (star tracker
// first, then GPS, then centroids), each in the variant's order.
//
// Each input is a first-in first-out link: a sample leaves at the first tick
// at or after its stamp, and never before the samples ahead of it in the
// variant's vector. A generated variant is time-sorted, so that is simply "at
// its stamp"; the delivery faults of sim/faults.hpp (duplicated, reordered,
// late samples) are written as the vectors' order and played by this rule.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <tuple>
#include <type_traits>
#include <vector>

#include "calib/sim/variant.hpp"
#include "calib/task/input_channels.hpp"

namespace calib::sim {

// Where a variant records each input (time-sorted as generated; in delivery order after faults).
inline constexpr auto kRecordedInputs =
    std::make_tuple(&VariantData::star_tracker, &VariantData::gps, &VariantData::centroids);

template <InputSample S>
const std::vector<S>& recorded(const VariantData& v) {
  return v.*std::get<std::vector<S> VariantData::*>(kRecordedInputs);
}
template <InputSample S>
std::vector<S>& recorded(VariantData& v) {
  return v.*std::get<std::vector<S> VariantData::*>(kRecordedInputs);
}

inline std::vector<double> tick_times(const VariantData& v, double period_s, double flush_s) {
  std::vector<double> t;
  const auto grid = [&](double ts) { return std::ceil(ts / period_s - 1e-9) * period_s; };
  for_each_input([&]<class S>(std::type_identity<S>) {
    for (const S& s : recorded<S>(v)) t.push_back(grid(InputTraits<S>::time_of(s)));
  });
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

// Per input (kInputIndex), the number of its samples delivered so far.
struct PlaybackCursor {
  std::array<std::size_t, kInputCount> delivered{};
};

// Delivers every sample with time <= tick not delivered yet. The sink takes
// every input's sample type (e.g. calib::TaskSink, or a generic lambda).
template <class Sink>
void deliver_until(const VariantData& v, double tick, PlaybackCursor& c, Sink&& sink) {
  for_each_input([&]<class S>(std::type_identity<S>) {
    const std::vector<S>& samples = recorded<S>(v);
    std::size_t& next = c.delivered[kInputIndex<S>];
    while (next < samples.size() && InputTraits<S>::time_of(samples[next]) <= tick) sink(samples[next++]);
  });
}

}  // namespace calib::sim
