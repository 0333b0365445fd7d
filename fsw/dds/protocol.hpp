#pragma once
// The lock-step protocol of the SIL rig (docs/dds.md "Lock-step"): the states
// of the task's DDS link, the reasons the DDS layer rejects a sample (counted
// on TaskHealth.link_rejected), the TickAck statuses and the tick queue of
// calib-task. The per-input staging capacities, shared by calib-task (which
// preallocates them) and calib-sim (which refuses to play a scenario that would
// overflow them), are rows of inputs.hpp.
#include <cstdint>

#include "calib_topics.h"

namespace calib::dds {

// Ticks the task can hold before it steps them (preallocated).
inline constexpr int kStageTicks = 8;

enum class LinkState : std::uint8_t {
  kWaitingConfig = 0,  // no (valid) CalibrationConfig + MarkerCatalogue yet
  kWaitingSim,         // configured; not every input reader has matched a writer
  kReady,              // configured, inputs matched, TickAck(seq 0) sent; no tick yet
  kRunning,            // ticks arriving
  kStalled,            // no tick for longer than --stall-s in the middle of a run
  kFinished,           // the run's last tick is done
  kIdleTimeout,        // exiting: no tick for --idle-timeout-s
  kShutdown,           // exiting on SIGINT / SIGTERM
  kCount
};

constexpr const char* to_string(LinkState s) {
  switch (s) {
    case LinkState::kWaitingConfig: return "waiting_config";
    case LinkState::kWaitingSim: return "waiting_sim";
    case LinkState::kReady: return "ready";
    case LinkState::kRunning: return "running";
    case LinkState::kStalled: return "stalled";
    case LinkState::kFinished: return "finished";
    case LinkState::kIdleTimeout: return "idle_timeout";
    case LinkState::kShutdown: return "shutdown";
    case LinkState::kCount: break;
  }
  return "unknown";
}

// Rejections by the task's DDS layer, before a sample reaches CalibrationTask.
enum class LinkRejectReason : std::uint8_t {
  kNone = 0,
  kNotConfigured,      // sensor sample or tick before the run's configuration
  kForeignRun,         // run_id is not the configured run's
  kStaleSample,        // seq already received (duplicate or older)
  kSequenceGap,        // seq skipped ahead (within the staging capacity): samples lost, tick incomplete
  kStagingOverflow,    // more samples between two ticks than the staging capacity
  kTickOutOfOrder,     // tick seq already queued (a repeat or an older tick): dropped
  kTickQueueFull,      // more pending ticks than kStageTicks
  kConfigRejected,     // CalibrationConfig or catalogue refused by CalibrationTask::init/load_catalogue
  kTakeError,          // dds_take returned an error
  kWriteError,         // dds_write of an output failed
  // Rogue writers (docs/dds.md "Rogue writers"); appended, so the indices above stay.
  kForeignWriter,      // a sample of the run from a writer other than the one pinned for its topic
  kControlRefused,     // config or catalogue that would change the configured run (other run_id or content)
  kSequenceJump,       // seq beyond what the sim can have published (refused, not adopted)
  kMalformedBatch,     // a CentroidBatch whose count is outside 1..MAX_BATCH_CENTROIDS: its seq taken, no centroid
  kCount
};

inline constexpr int kLinkRejectReasonCount = static_cast<int>(LinkRejectReason::kCount);

constexpr const char* to_string(LinkRejectReason r) {
  switch (r) {
    case LinkRejectReason::kNone: return "none";
    case LinkRejectReason::kNotConfigured: return "not_configured";
    case LinkRejectReason::kForeignRun: return "foreign_run";
    case LinkRejectReason::kStaleSample: return "stale_sample";
    case LinkRejectReason::kSequenceGap: return "sequence_gap";
    case LinkRejectReason::kStagingOverflow: return "staging_overflow";
    case LinkRejectReason::kTickOutOfOrder: return "tick_out_of_order";
    case LinkRejectReason::kTickQueueFull: return "tick_queue_full";
    case LinkRejectReason::kConfigRejected: return "config_rejected";
    case LinkRejectReason::kTakeError: return "take_error";
    case LinkRejectReason::kWriteError: return "write_error";
    case LinkRejectReason::kForeignWriter: return "foreign_writer";
    case LinkRejectReason::kControlRefused: return "control_refused";
    case LinkRejectReason::kSequenceJump: return "sequence_jump";
    case LinkRejectReason::kMalformedBatch: return "malformed_batch";
    case LinkRejectReason::kCount: break;
  }
  return "unknown";
}

enum class AckStatus : std::uint8_t {
  kReady = calib_msg_ACK_READY,
  kOk = calib_msg_ACK_OK,
  kIncomplete = calib_msg_ACK_INCOMPLETE,
  kStepRejected = calib_msg_ACK_STEP_REJECTED,
  kResumed = calib_msg_ACK_RESUMED,
};

constexpr const char* to_string(AckStatus s) {
  switch (s) {
    case AckStatus::kReady: return "ready";
    case AckStatus::kOk: return "ok";
    case AckStatus::kIncomplete: return "incomplete";
    case AckStatus::kStepRejected: return "step_rejected";
    case AckStatus::kResumed: return "resumed";
  }
  return "unknown";
}

static_assert(kLinkRejectReasonCount <= calib_msg_MAX_LINK_REASONS, "TaskHealth.link_rejected too small");

}  // namespace calib::dds
