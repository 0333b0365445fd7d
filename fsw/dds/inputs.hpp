#pragma once
// The wire binding of each task input (calib/task/input_channels.hpp): its
// message type (and so its topic, topics.hpp TopicOf), the cumulative count
// SimTick announces for it, its block on the health topic, and what calib-task
// preallocates for it, and how many samples one message carries. The
// conversions are the to_msg / from_msg overloads of convert.hpp; the helpers
// below (WirePacker, for_each_sample) are the one place that packs samples
// into messages and unpacks them. calib-task's node, the lock-step player,
// the recorder, the monitor and the capacity check of a SIL run iterate over
// these rows; the IDL fields keep their names, so the wire format is the one
// of idl/calib_topics.idl.
#include <cstddef>
#include <cstdint>
#include <tuple>
#include <type_traits>

#include "calib_topics.h"
#include "calib/dds/convert.hpp"
#include "calib/task/input_channels.hpp"

namespace calib::dds {

template <class Sample>
struct InputWire;

template <>
struct InputWire<StarTrackerSample> {
  using Msg = calib_msg_StarTrackerAttitude;
  static constexpr int per_message = 1;  // samples a message carries at most
  static constexpr auto announced = &calib_msg_SimTick::n_star_tracker;
  static constexpr auto health = &calib_msg_TaskHealth::star_tracker;
  static constexpr int take_batch = 32;  // samples per dds_take
  static constexpr int staging = 256;    // samples calib-task holds between two ticks
};

template <>
struct InputWire<GpsFix> {
  using Msg = calib_msg_GpsFix;
  static constexpr int per_message = 1;
  static constexpr auto announced = &calib_msg_SimTick::n_gps;
  static constexpr auto health = &calib_msg_TaskHealth::gps;
  static constexpr int take_batch = 32;
  static constexpr int staging = 64;
};

// A tick's centroids travel in batches (CentroidBatch, per_message a
// sample): an image is one write, not one per marker (docs/performance.md
// "Centroid batches"). seq, announced and staging count batches.
template <>
struct InputWire<MarkerCentroid> {
  using Msg = calib_msg_CentroidBatch;
  static constexpr int per_message = calib_msg_MAX_BATCH_CENTROIDS;
  static constexpr auto announced = &calib_msg_SimTick::n_centroid_batch;
  static constexpr auto health = &calib_msg_TaskHealth::centroid;
  static constexpr int take_batch = 8;
  static constexpr int staging = 8;  // batches: 256 centroids, as many as before the batching
};

template <InputSample S>
using MsgOf = typename InputWire<S>::Msg;

template <InputSample S>
inline constexpr int kPerMessage = InputWire<S>::per_message;

// The samples message m carries (0: a malformed batch, which carries none).
inline int samples_in(const calib_msg_StarTrackerAttitude&) { return 1; }
inline int samples_in(const calib_msg_GpsFix&) { return 1; }
inline int samples_in(const calib_msg_CentroidBatch& m) { return valid_entries(m); }

// fn(sample) for each sample message m carries, in order.
template <class Msg, class Fn>
void for_each_sample(const Msg& m, Fn&& fn) {
  if constexpr (requires { m.count; }) {
    for (int i = 0; i < samples_in(m); ++i) fn(from_msg(m.centroids[i]));
  } else {
    fn(from_msg(m));
  }
}

// Packs one input's samples into its messages, tick by tick, in order:
// add() each sample the tick delivers, then flush(). emit(msg) gets every
// message as it is complete, its seq the input's running message count.
template <InputSample S>
class TickPacker {
 public:
  void start(std::uint32_t run_id) {
    run_id_ = run_id;
    seq_ = 0;
    m_ = MsgOf<S>{};
  }
  [[nodiscard]] std::uint32_t messages() const { return seq_; }  // emitted in the run so far

  template <class Emit>
  void add(const S& s, Emit&& emit) {
    if constexpr (kPerMessage<S> == 1) {
      to_msg(s, run_id_, ++seq_, m_);
      emit(m_);
    } else {
      to_msg(s, m_.centroids[m_.count++]);
      if (m_.count == kPerMessage<S>) flush(emit);
    }
  }

  template <class Emit>
  void flush(Emit&& emit) {
    if constexpr (kPerMessage<S> > 1) {
      if (m_.count == 0) return;
      m_.run_id = run_id_;
      m_.seq = ++seq_;
      emit(m_);
      m_ = MsgOf<S>{};
    }
  }

 private:
  std::uint32_t run_id_{0};
  std::uint32_t seq_{0};
  MsgOf<S> m_{};
};

// Every input's packer: what the sim writes at each tick and what its SimTick
// announces. The lock-step player writes with it, and whoever must know the
// counts of a run (a rewind to a resumed tick, the recorder's check of the
// ticks) replays the same packing without writing.
class WirePacker {
 public:
  void start(std::uint32_t run_id) {
    for_each_input([&]<class S>(std::type_identity<S>) { packer<S>().start(run_id); });
  }
  // deliver(sink) calls sink(sample) for every sample of the tick, in
  // delivery order (sim::deliver_until); emit(std::type_identity<S>, msg)
  // gets each message of input S.
  template <class Deliver, class Emit>
  void tick(Deliver&& deliver, Emit&& emit) {
    deliver([&]<class S>(const S& s) {
      packer<S>().add(s, [&](const MsgOf<S>& m) { emit(std::type_identity<S>{}, m); });
    });
    for_each_input([&]<class S>(std::type_identity<S> id) {
      packer<S>().flush([&](const MsgOf<S>& m) { emit(id, m); });
    });
  }
  // Messages of input S emitted in the run: the count SimTick announces.
  template <InputSample S>
  [[nodiscard]] std::uint32_t messages() const {
    return std::get<TickPacker<S>>(packers_).messages();
  }
  // Writes every input's count into t.
  void announce(calib_msg_SimTick& t) const {
    for_each_input([&]<class S>(std::type_identity<S>) { t.*InputWire<S>::announced = messages<S>(); });
  }

 private:
  template <InputSample S>
  TickPacker<S>& packer() {
    return std::get<TickPacker<S>>(packers_);
  }
  PerInput<TickPacker> packers_;
};

}  // namespace calib::dds
