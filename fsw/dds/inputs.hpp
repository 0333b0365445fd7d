#pragma once
// The wire binding of each task input (calib/task/input_channels.hpp): its
// message type (and so its topic, topics.hpp TopicOf), the cumulative count
// SimTick announces for it, its block on the health topic, and what calib-task
// preallocates for it. The conversions are the to_msg / from_msg overloads of
// convert.hpp. calib-task's node, the lock-step player, the monitor and the
// capacity check of a SIL run iterate over these rows; the IDL fields keep
// their names, so the wire format is the one of idl/calib_topics.idl.
#include "calib_topics.h"
#include "calib/task/input_channels.hpp"

namespace calib::dds {

template <class Sample>
struct InputWire;

template <>
struct InputWire<StarTrackerSample> {
  using Msg = calib_msg_StarTrackerAttitude;
  static constexpr auto announced = &calib_msg_SimTick::n_star_tracker;
  static constexpr auto health = &calib_msg_TaskHealth::star_tracker;
  static constexpr int take_batch = 32;  // samples per dds_take
  static constexpr int staging = 256;    // samples calib-task holds between two ticks
};

template <>
struct InputWire<GpsFix> {
  using Msg = calib_msg_GpsFix;
  static constexpr auto announced = &calib_msg_SimTick::n_gps;
  static constexpr auto health = &calib_msg_TaskHealth::gps;
  static constexpr int take_batch = 32;
  static constexpr int staging = 64;
};

template <>
struct InputWire<MarkerCentroid> {
  using Msg = calib_msg_MarkerCentroid;
  static constexpr auto announced = &calib_msg_SimTick::n_centroid;
  static constexpr auto health = &calib_msg_TaskHealth::centroid;
  static constexpr int take_batch = 32;
  static constexpr int staging = 256;
};

template <InputSample S>
using MsgOf = typename InputWire<S>::Msg;

}  // namespace calib::dds
