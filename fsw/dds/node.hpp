#pragma once
// The skeleton every DDS process of the rig is built from - calib-task
// (fsw/app), calib-sim's lock-step player (sim/dds) and the ground monitor
// (ground/dds): a participant with a guard condition and a waitset; reader and
// writer ports whose QoS is the one table (qos.cpp), created and checked in
// one call; one bounded drain; and the monotonic clock of their timeouts.
//
// Flight rules: no exceptions, no heap after creation (ports hold their take
// buffers), errors as return codes; sim and ground turn them into exceptions
// or messages. Declare the NodeCore before the ports: members are destroyed in
// reverse order, and the participant must go last (entities.hpp).
#include <cstdint>
#include <initializer_list>
#include <type_traits>

#include <dds/dds.h>
#include "calib/dds/entities.hpp"
#include "calib/dds/security.hpp"

namespace calib::dds {

// Seconds on CLOCK_MONOTONIC: for timeouts and health reports, never for the calibration.
double wall_now();

// Bound of one drain: at most this many take buffers full per call.
inline constexpr int kMaxTakeRounds = 64;

// DDS_RETCODE_OK, or the creation error of the first entity of the list that failed.
dds_return_t first_error(std::initializer_list<const Entity*> entities);

// A subscription to the topic of Msg: topic, reader, a read condition to attach
// to the node's waitset, and a take buffer of Batch samples.
template <class Msg, int Batch>
struct ReaderPort {
  Topic topic;
  Reader<Msg> reader;
  ReadCondition data;
  TakeBuffer<Msg, Batch> buffer;

  dds_return_t create(const Participant& p) {
    topic = Topic::of<Msg>(p);
    reader = Reader<Msg>(p, topic);
    data = ReadCondition(reader);
    return first_error({&topic, &reader, &data});
  }

  // Takes what is available, at most kMaxTakeRounds buffers full, and calls
  // fn(const Msg&) - or fn(const Msg&, const dds_sample_info_t&), to know the
  // writer - on each valid sample in order. DDS_RETCODE_OK, or the error of a
  // failed take (which ends the drain).
  template <class Fn>
  dds_return_t drain(Fn&& fn) {
    for (int round = 0; round < kMaxTakeRounds; ++round) {
      const dds_return_t n = buffer.take(reader);
      if (n < 0) return n;
      if (n == 0) break;
      for (int i = 0; i < n; ++i) {
        if (!buffer.valid(i)) continue;
        if constexpr (std::is_invocable_v<Fn&, const Msg&, const dds_sample_info_t&>) {
          fn(buffer[i], buffer.info(i));
        } else {
          fn(buffer[i]);
        }
      }
    }
    return DDS_RETCODE_OK;
  }
};

// A publication on the topic of Msg.
template <class Msg>
struct WriterPort {
  Topic topic;
  Writer<Msg> writer;

  dds_return_t create(const Participant& p) {
    topic = Topic::of<Msg>(p);
    writer = Writer<Msg>(p, topic);
    return first_error({&topic, &writer});
  }
  dds_return_t write(const Msg& m) const { return writer.write(m); }
};

// Creates every port on p, in order, until one fails: DDS_RETCODE_OK or that error.
template <class... Ports>
dds_return_t create_ports(const Participant& p, Ports&... ports) {
  dds_return_t rc = DDS_RETCODE_OK;
  ((rc = rc == DDS_RETCODE_OK ? ports.create(p) : rc), ...);
  return rc;
}

// The node's participant, the guard condition that interrupts its waits (set
// by a SignalWatcher) and its waitset.
class NodeCore {
 public:
  // DDS_RETCODE_OK, or the error of the first entity that could not be created
  // (participant().ok() tells whether it was the participant). The participant
  // is plain, or has `security`'s identity (security.hpp; a refusal is
  // explained on stderr there).
  dds_return_t create(dds_domainid_t domain, const SecurityIdentity& security = {});
  // Attaches the conditions (tags 0, 1, ... in order), then the guard.
  dds_return_t attach(std::initializer_list<const Entity*> conditions) const;

  [[nodiscard]] const Participant& participant() const { return participant_; }
  [[nodiscard]] const GuardCondition& guard() const { return guard_; }
  [[nodiscard]] const WaitSet& waitset() const { return waitset_; }

 private:
  Participant participant_;  // first: deleted last
  GuardCondition guard_;
  WaitSet waitset_;
};

}  // namespace calib::dds
