#pragma once
// Task-level outcome codes. The core's calib::Status describes numerical and
// configuration failures of one computation; the task additionally rejects
// inputs for reasons that only make sense for a stream of samples (order,
// buffering, bracketing, timeouts, catalogue membership). Those live here so
// that fsw/core stays untouched. Every rejection the task makes is counted under
// exactly one TaskRejectReason in TaskHealth; a rejection by the core update
// (OnboardCalibrator::update) is counted as kCoreRejected and, in addition, by
// its calib::Status.
#include <cstdint>

#include "calib/core/status.hpp"

namespace calib {

enum class TaskRejectReason : std::uint8_t {
  kNone = 0,             // accepted / success
  kNotInitialised,       // input or call before a successful init()
  kNonFinite,            // NaN or Inf in a time or a value
  kNonUnitQuaternion,    // | |q| - 1 | > kQuaternionNormTolerance (core tolerance)
  kBadTrackerId,         // tracker_id >= the configured number of trackers
  kOffFocalPlane,        // centroid outside the detector of the model camera
  kOutOfOrder,           // time earlier than the last accepted sample of the same sensor,
                         // or a centroid whose slot in the processing order has passed
  kTooFarAhead,          // stamped more than max_lead_s after the last tick (a bad time
                         // stamp would otherwise block the sensor's stream)
  kDuplicate,            // a centroid with the same (exposure, image, marker) key is pending
                         // or was the last one processed
  kBufferFull,           // the sensor's fixed-capacity buffer is full
  kUnknownMarker,        // marker id not in the loaded catalogue
  kNotBracketed,         // time earlier than the oldest sample: can never be bracketed
  kNoSampleYet,          // no sample at or after the time yet (interpolation only; the
                         // task waits and never counts this as a rejection)
  kSampleGap,            // the bracketing samples are further apart than the tolerance
  kTrackerDisagreement,  // a tracker's interpolated attitude is too far from the mean
  kTimedOut,             // centroid still unresolved max_wait_s after its exposure
  kCoreRejected,         // OnboardCalibrator::update returned an error (see core_rejected)
  kBadArgument,          // null pointer, negative count, inconsistent arrays
  kImplausible,          // a GPS fix farther than gps_max_jump_m from the previous one propagated
  kInconsistentPair,     // a centroid whose angle to another marker of its image disagrees with
                         // the catalogue's (TaskConfig::pair_check)
  kRolledBack,           // applied, then taken out again by a recovery (TaskConfig::recovery): its
                         // residual against the consensus of the run's markers is gross
  kCount                 // number of codes; keep last
};

inline constexpr int kTaskRejectReasonCount = static_cast<int>(TaskRejectReason::kCount);

constexpr const char* to_string(TaskRejectReason r) {
  switch (r) {
    case TaskRejectReason::kNone: return "none";
    case TaskRejectReason::kNotInitialised: return "not_initialised";
    case TaskRejectReason::kNonFinite: return "non_finite";
    case TaskRejectReason::kNonUnitQuaternion: return "non_unit_quaternion";
    case TaskRejectReason::kBadTrackerId: return "bad_tracker_id";
    case TaskRejectReason::kOffFocalPlane: return "off_focal_plane";
    case TaskRejectReason::kOutOfOrder: return "out_of_order";
    case TaskRejectReason::kTooFarAhead: return "too_far_ahead";
    case TaskRejectReason::kDuplicate: return "duplicate";
    case TaskRejectReason::kBufferFull: return "buffer_full";
    case TaskRejectReason::kUnknownMarker: return "unknown_marker";
    case TaskRejectReason::kNotBracketed: return "not_bracketed";
    case TaskRejectReason::kNoSampleYet: return "no_sample_yet";
    case TaskRejectReason::kSampleGap: return "sample_gap";
    case TaskRejectReason::kTrackerDisagreement: return "tracker_disagreement";
    case TaskRejectReason::kTimedOut: return "timed_out";
    case TaskRejectReason::kCoreRejected: return "core_rejected";
    case TaskRejectReason::kBadArgument: return "bad_argument";
    case TaskRejectReason::kImplausible: return "implausible";
    case TaskRejectReason::kInconsistentPair: return "inconsistent_pair";
    case TaskRejectReason::kRolledBack: return "rolled_back";
    case TaskRejectReason::kCount: break;
  }
  return "unknown";
}

// The task's counterpart of calib::Result: a value with the reason it is (not)
// valid. `value` is meaningful only when ok().
template <class T>
struct TaskResult {
  T value{};
  TaskRejectReason reason{TaskRejectReason::kNotInitialised};
  [[nodiscard]] constexpr bool ok() const { return reason == TaskRejectReason::kNone; }
  static TaskResult success(const T& v) { return TaskResult{v, TaskRejectReason::kNone}; }
  static TaskResult failure(TaskRejectReason r) { return TaskResult{T{}, r}; }
};

// Maps a core input-check status to the task reason with the same meaning.
constexpr TaskRejectReason reason_from_status(Status s) {
  switch (s) {
    case Status::kOk: return TaskRejectReason::kNone;
    case Status::kNonFinite: return TaskRejectReason::kNonFinite;
    case Status::kNonUnitQuaternion: return TaskRejectReason::kNonUnitQuaternion;
    case Status::kOffFocalPlane: return TaskRejectReason::kOffFocalPlane;
    case Status::kNotInitialised: return TaskRejectReason::kNotInitialised;
    default: break;
  }
  return TaskRejectReason::kBadArgument;
}

}  // namespace calib
