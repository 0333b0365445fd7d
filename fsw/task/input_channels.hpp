#pragma once
// The calibration task's sensor inputs, described once: star tracker, GPS,
// marker centroids. Code that moves samples towards the task iterates over
// this list instead of naming the inputs: the task's admission
// (CalibrationTask::on_input), calib-task's DDS node, the lock-step player,
// the playback cursor (sim/playback.hpp), the task sink and the monitor. The
// list's order is the delivery order at a tick - star tracker, then GPS, then
// centroids (docs/dds.md "Lock-step") - and every loop over it keeps it.
//
// A new input brings: its sample type (calib/core/sensor_samples.hpp); an
// InputTraits specialisation and its place in `Inputs` here; its own checks,
// buffer and use in CalibrationTask (the check/store overloads); its wire
// binding, a row of calib/dds/inputs.hpp plus its message in idl/; the vector
// a variant records it in (sim/playback.hpp, kRecordedInputs).
#include <array>
#include <cstdint>
#include <tuple>
#include <type_traits>

#include "calib/core/sensor_samples.hpp"

namespace calib {

// Capacities of the task's input buffers (compile-time, flight rule "bounded everything").
inline constexpr int kMaxTrackers = 4;               // star trackers averaged
inline constexpr int kTrackerBufferCapacity = 256;   // samples kept per tracker
inline constexpr int kGpsBufferCapacity = 64;        // GPS fixes kept
inline constexpr int kMaxPendingCentroids = 128;     // centroids waiting for bracketing

// The inputs as a type list, in delivery order.
template <class... Samples>
struct InputList {
  static constexpr int size = sizeof...(Samples);

  // fn(std::type_identity<S>{}) for every input S, in order.
  template <class Fn>
  static constexpr void for_each(Fn&& fn) {
    (fn(std::type_identity<Samples>{}), ...);
  }
  // pred(std::type_identity<S>{}) for the inputs in order, until one is false.
  template <class Pred>
  static constexpr bool all(Pred&& pred) {
    return (pred(std::type_identity<Samples>{}) && ...);
  }
  // std::tuple<T<S>...>: one T per input (buffers, ports, counters).
  template <template <class> class T>
  using Each = std::tuple<T<Samples>...>;

  // Position of X in the list, -1 if X is not an input.
  template <class X>
  static constexpr int index_of() {
    constexpr bool match[] = {std::is_same_v<X, Samples>...};
    for (int i = 0; i < size; ++i) {
      if (match[i]) return i;
    }
    return -1;
  }
};

using Inputs = InputList<StarTrackerSample, GpsFix, MarkerCentroid>;

inline constexpr int kInputCount = Inputs::size;
template <class S>
concept InputSample = Inputs::index_of<S>() >= 0;
template <InputSample S>
inline constexpr int kInputIndex = Inputs::index_of<S>();
template <template <class> class T>
using PerInput = Inputs::Each<T>;

template <class Fn>
constexpr void for_each_input(Fn&& fn) {
  Inputs::for_each(fn);
}
template <class Pred>
constexpr bool all_inputs(Pred&& pred) {
  return Inputs::all(pred);
}

// Per input: its name (health reports, logs), its time stamp, its time-ordered
// streams (InputOrder) and its counters in TaskHealth.
template <class Sample>
struct InputTraits;

template <>
struct InputTraits<StarTrackerSample> {
  static constexpr const char* name = "star_tracker";
  static double time_of(const StarTrackerSample& s) { return s.t_s; }
  static constexpr int streams = kMaxTrackers;  // one per tracker
  // Valid once the tracker id has been checked against the configured trackers.
  static int stream_of(const StarTrackerSample& s) { return s.tracker_id; }
  static auto& counters(auto& task_health) { return task_health.star_tracker; }
};

template <>
struct InputTraits<GpsFix> {
  static constexpr const char* name = "gps";
  static double time_of(const GpsFix& g) { return g.t_s; }
  static constexpr int streams = 1;
  static int stream_of(const GpsFix&) { return 0; }
  static auto& counters(auto& task_health) { return task_health.gps; }
};

template <>
struct InputTraits<MarkerCentroid> {
  static constexpr const char* name = "centroid";
  static double time_of(const MarkerCentroid& c) { return c.t_exposure_s; }
  static constexpr int streams = 1;  // the camera
  static int stream_of(const MarkerCentroid&) { return 0; }
  static auto& counters(auto& task_health) { return task_health.centroid; }
};

// The ordering rule every input obeys (fsw/task/README.md "Ordering rules"):
// within a stream, time does not decrease. A sample stamped before the last
// accepted sample of its stream is out of order; equal times are accepted.
template <InputSample S>
class InputOrder {
 public:
  [[nodiscard]] bool accepts(const S& s) const {
    const int k = InputTraits<S>::stream_of(s);
    return !have_[k] || InputTraits<S>::time_of(s) >= last_t_[k];
  }
  // Records s as the last accepted sample of its stream.
  void advance(const S& s) {
    const int k = InputTraits<S>::stream_of(s);
    last_t_[k] = InputTraits<S>::time_of(s);
    have_[k] = true;
  }

  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.last_t_, s.have_);
  }

 private:
  std::array<double, InputTraits<S>::streams> last_t_{};
  std::array<bool, InputTraits<S>::streams> have_{};
};

}  // namespace calib
