#include "calib/dds/qos.hpp"

namespace calib::dds {

// | topic                  | writer                          | reader              | why
// |------------------------|---------------------------------|---------------------|-----------------------------
// | star tracker, GPS,     | reliable, keep-all, volatile    | reliable, keep-all  | lock-step needs every sample;
// | centroid, sim tick     | (blocks <= 10 s when full)      | volatile            | only the live task matters
// | tick ack               | reliable, keep-last 1,          | reliable, keep-all, | a sim that matches after the
// |                        | transient-local, DS keep-last 1 | transient-local     | task's "ready" (seq 0) still gets it;
// |                        |                                 |                     | lock-step: one ack in flight (below)
// | config, catalogue      | reliable, keep-last 1,          | reliable,           | published once before the run;
// |                        | transient-local, DS keep-last 1 | keep-last 1, TL     | the task may start after the sim
// | estimate, health       | reliable, keep-last 32,         | reliable, keep-all, | a slow monitor can never block
// |                        | transient-local, DS keep-last 1 | transient-local     | the task; late joiners get the latest
// | truth                  | reliable, keep-last 1, TL, DS 1 | reliable, keep-all  | once per run, late joiners too
// | exposure truth         | reliable, keep-all, volatile    | reliable, keep-all  | once per image, with the ticks;
// |                        | (blocks <= 10 s when full)      | volatile            | a recorder is there from the start
//
// DS = durability service: Cyclone keeps that many samples per instance for
// late-joining readers of a transient-local writer (its default is keep-last
// 1; it is set explicitly so that the choice is visible). The task's writers
// are all keep-last, so a full history never blocks them (their 100 ms
// reliability bound stays as a bound); the sim's block at most 10 s.
//
// The ack writer keeps the last ack only. In lock-step the task writes ack N
// only after tick N, which the sim publishes only after it has taken ack N-1,
// so no ack is ever replaced before the sim has it and keep-all bought
// nothing. It cost memory: a keep-all writer holds every ack its reader has
// not yet acknowledged at the protocol level (an ACKNACK answers a
// heartbeat, not each sample), so a scheduling hiccup piled up hundreds of
// them, and Cyclone keeps the high-water mark for the process's life (its
// writer-history hash table never shrinks; freed history nodes and sample
// buffers go to freelists of up to 8192 entries): calib-task's resident
// memory crept up during long runs (docs/reliability.md, "Soak").
QosSpec qos_spec(TopicId id, Role role) {
  QosSpec s;
  switch (id) {
    case TopicId::kStarTracker:
    case TopicId::kGps:
    case TopicId::kCentroid:
    case TopicId::kTick:
    case TopicId::kExposureTruth:
      s.keep_all = true;
      s.transient_local = false;
      s.max_blocking = DDS_SECS(10);
      break;
    case TopicId::kAck:
      s.keep_all = role == Role::kReader;
      s.depth = 1;
      s.transient_local = true;
      s.max_blocking = DDS_MSECS(100);
      break;
    case TopicId::kConfig:
    case TopicId::kCatalogue:
      s.keep_all = false;
      s.depth = 1;
      s.transient_local = true;
      s.max_blocking = DDS_SECS(10);
      break;
    case TopicId::kEstimate:
    case TopicId::kHealth:
      s.keep_all = role == Role::kReader;
      s.depth = 32;
      s.transient_local = true;
      s.max_blocking = DDS_MSECS(100);
      break;
    case TopicId::kTruth:
      s.keep_all = role == Role::kReader;
      s.depth = 1;
      s.transient_local = true;
      s.max_blocking = DDS_SECS(10);
      break;
    case TopicId::kCount:
      break;
  }
  s.durability_service_depth = 1;
  return s;
}

Qos::Qos(const QosSpec& spec) : q_(dds_create_qos()) {
  if (q_ == nullptr) return;
  dds_qset_reliability(q_, spec.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT, spec.max_blocking);
  dds_qset_history(q_, spec.keep_all ? DDS_HISTORY_KEEP_ALL : DDS_HISTORY_KEEP_LAST, spec.keep_all ? 0 : spec.depth);
  dds_qset_durability(q_, spec.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  if (spec.transient_local) {
    dds_qset_durability_service(q_, 0, DDS_HISTORY_KEEP_LAST, spec.durability_service_depth, DDS_LENGTH_UNLIMITED,
                                DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  }
}

}  // namespace calib::dds
