#include "calib/dds/qos.hpp"

namespace calib::dds {

// | topic                  | writer                          | reader              | why
// |------------------------|---------------------------------|---------------------|-----------------------------
// | star tracker, GPS,     | reliable, keep-all, volatile    | reliable, keep-all  | lock-step needs every sample;
// | centroid, sim tick     | (blocks <= 10 s when full)      | volatile            | only the live task matters
// | tick ack               | reliable, keep-all,             | reliable, keep-all, | a sim that matches after the
// |                        | transient-local, DS keep-last 1 | transient-local     | task's "ready" (seq 0) still gets it
// | config, catalogue      | reliable, keep-last 1,          | reliable,           | published once before the run;
// |                        | transient-local, DS keep-last 1 | keep-last 1, TL     | the task may start after the sim
// | estimate, health       | reliable, keep-last 32,         | reliable, keep-all, | a slow monitor can never block
// |                        | transient-local, DS keep-last 1 | transient-local     | the task; late joiners get the latest
// | truth                  | reliable, keep-last 1, TL, DS 1 | reliable, keep-all  | once per run, late joiners too
//
// DS = durability service: Cyclone keeps that many samples per instance for
// late-joining readers of a transient-local writer (its default is keep-last
// 1; it is set explicitly so that the choice is visible). The task's writers
// block at most 100 ms (a keep-last writer never blocks; the ack writer could
// only if the sim stopped acknowledging), the sim's 10 s.
QosSpec qos_spec(TopicId id, Role role) {
  QosSpec s;
  switch (id) {
    case TopicId::kStarTracker:
    case TopicId::kGps:
    case TopicId::kCentroid:
    case TopicId::kTick:
      s.keep_all = true;
      s.transient_local = false;
      s.max_blocking = DDS_SECS(10);
      break;
    case TopicId::kAck:
      s.keep_all = true;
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
