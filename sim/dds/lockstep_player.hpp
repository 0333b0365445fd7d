#pragma once
// The sim side of the lock-step protocol (docs/dds.md), as a reusable player:
// calib-sim is a command line around it; the node's no-heap test and the
// latency benchmark drive calib-task with it.
//
//   LockStepPlayer p(domain, security_dir);
//   p.start_run(run);                      // config, catalogue, truth (transient-local)
//   p.wait_ready(timeout, monitors);       // TickAck(seq 0, READY) + writers matched
//   for k: p.publish_samples(k); p.publish_tick(k); p.wait_ack(k + 1, timeout);
//
// Ack-listener mode (set_ack_listener(true); calib-sim's default, docs/dds.md
// "The sim's ack listener"): the ack reader's data-available listener, on
// Cyclone's receive thread that delivered the ack, takes the acks and plays
// the next tick at once on an OK ack:
//   p.play_on(k, end);                     // tick k from here, ticks k+1 .. end-1 from the listener
//   p.wait_played(timeout);                // until the ack of the last tick played (or anything unusual)
// The bytes written per tick are those of the loop; only the thread differs.
#include <cstdint>
#include <memory>
#include <string>

#include "calib_topics.h"
#include "calib/dds/entities.hpp"
#include "calib/dds/signals.hpp"
#include "calib/dds/trace.hpp"
#include "calib/sim/dds/sil_run.hpp"
#include "calib/sim/playback.hpp"

namespace calib::sil {

class LockStepPlayer {
 public:
  // kSetupFailed: the operator process (secure runs) ended with an error.
  // kResumed (wait_ack): the task restarted from its checkpoint; play on from
  // tick resume_tick() after rewind() and wait_matched().
  // kWriteFailed (wait_played): the listener's write of a tick failed (played() is that tick).
  enum class Wait : std::uint8_t { kOk, kTimeout, kInterrupted, kSetupFailed, kResumed, kWriteFailed };

  // Plain (security_dir empty): one participant writes everything. Secure:
  // this participant has role `sim` of the PKI in security_dir (sensors,
  // ticks, truth; reads acks and health) and each run's config and catalogue
  // are written by an OperatorProcess (operator_process.hpp), the executable
  // operator_exe (calib-sim) with role `operator`. Throws std::runtime_error
  // if an entity cannot be created (a participant refused by DDS Security is
  // explained on stderr first).
  explicit LockStepPlayer(int domain, const std::string& security_dir = {}, const std::string& operator_exe = {});
  ~LockStepPlayer();
  LockStepPlayer(const LockStepPlayer&) = delete;
  LockStepPlayer& operator=(const LockStepPlayer&) = delete;

  [[nodiscard]] const dds::Participant& participant() const;
  [[nodiscard]] dds_entity_t guard() const;  // attach-able; set by a SignalWatcher to interrupt waits

  // Starts a run of `run` (which must outlive the run) with a fresh run id:
  // publishes config, catalogue (secure: through the operator process) and
  // truth. Returns the run id.
  std::uint32_t start_run(const SilRun& run);
  [[nodiscard]] std::uint32_t run_id() const;

  // Until calib-task has sent READY for this run, every sensor/tick writer
  // matched a reader, and (monitors > 0) the task's estimate writer matched
  // that many readers (from its health); a run with a moving truth also
  // until calib_exposure_truth has monitors + recorders readers (the monitor
  // and the recorder read it; a truth sent before they match is lost to them).
  // The player reads the task's health only for this: its health reader is
  // open from start_run until wait_ready returns kOk, not during the play
  // (no per-tick health packet to this process).
  Wait wait_ready(double timeout_s, int monitors = 0, const dds::SignalWatcher* signals = nullptr);
  [[nodiscard]] std::string readiness() const;  // for error messages
  // wait_ready and wait_matched also wait until every sensor and tick writer
  // has matched this many readers besides calib-task's: recorders
  // (calib-ground record), which must not miss the first samples of a run.
  void set_wait_recorders(int recorders);

  [[nodiscard]] std::size_t tick_count() const;
  // The samples sim::deliver_until gives for tick k (0-based), in its order,
  // each writer's in one packet (the sensor writers batch; each is flushed
  // here). False on a write error.
  bool publish_samples(std::size_t k);
  // SimTick k (seq k + 1) with the cumulative counts; last for the final tick.
  bool publish_tick(std::size_t k);
  // Until TickAck(seq) of this run arrived, or (kResumed) a restarted task
  // resumed the run: a RESUMED ack from a new writer, taken once the writer
  // of the READY ack is gone (no longer matched: its lease expired), for a
  // tick the sim has published (docs/dds.md "Warm restart").
  Wait wait_ack(std::uint32_t seq, double timeout_s, const dds::SignalWatcher* signals = nullptr);
  // After kResumed: the 0-based index of the next tick to play (the resumed
  // task has stepped every tick before it).
  [[nodiscard]] std::size_t resume_tick() const;
  [[nodiscard]] std::size_t resumes() const;
  // Makes tick k the next one publish_samples plays: the samples of ticks
  // before it count as published (their sequence numbers stay the same).
  void rewind(std::size_t k);
  // Until every sensor/tick writer has matched a reader again (after a resume).
  Wait wait_matched(double timeout_s, const dds::SignalWatcher* signals = nullptr);
  [[nodiscard]] std::uint8_t last_ack_status() const;
  // The seq of the latest ack of this run taken (0: none yet).
  [[nodiscard]] std::uint32_t last_ack_seq() const;

  // Ack-listener mode on (off by default): the acks are taken by the ack
  // reader's data-available listener, which plays the next tick of a
  // play_on() span itself; the waits of this class then sleep on a guard
  // condition the listener sets when it hands back (not on the ack reader:
  // that would wake the calling thread on every ack for nothing). Call
  // between runs (no wait in progress). Not for a calib-task node in the same
  // process and domain (tests/dds/test_task_node_no_heap.cpp): Cyclone
  // delivers a local sample inside the writer's call, so the task's ack write
  // would run this listener inside the task's tick listener. Throws
  // std::runtime_error if the listener cannot be set.
  void set_ack_listener(bool on);
  [[nodiscard]] bool ack_listener() const;
  // Publishes tick k (its samples, then its SimTick) from the calling thread;
  // in ack-listener mode the listener then publishes each next tick j < end
  // (and < tick_count()) when the OK ack of tick j-1 from the task's writer
  // arrives. Anything else - the last tick of the span, an ack that is not
  // OK, a RESUMED or foreign ack, a write error, the guard set (a signal) -
  // stops the span and wakes wait_played. Without the listener, tick k only.
  // False if tick k's writes failed.
  bool play_on(std::size_t k, std::size_t end);
  // Until the ack of the last tick played (by play_on or the listener:
  // played()) is in: kOk, that ack's seq last_ack_seq() and its status
  // last_ack_status(); kResumed as wait_ack; kTimeout when no new tick was
  // played and acknowledged for timeout_s; kInterrupted; kWriteFailed. The
  // span is over on return, whatever the outcome (the listener plays no more).
  Wait wait_played(double timeout_s, const dds::SignalWatcher* signals = nullptr);
  // The seq of the last tick whose writes were started (0: none this run).
  [[nodiscard]] std::uint32_t played() const;
  // Acks of this run from a writer other than the one of its READY ack (a
  // second calib-task or a rogue on the domain): ignored, counted here, with
  // a RESUMED ack that was never taken because the task's writer stayed alive.
  [[nodiscard]] std::size_t foreign_acks() const;

  // Stamps the sim's points of each tick's path into `trace` (null: off, the
  // default), with a delivery stamp on the ack reader (docs/performance.md
  // "DDS path breakdown"). Throws std::runtime_error if the listener cannot be set.
  void set_trace(dds::LatencyTrace* trace);

  // Keeps the transient-local writers' data acknowledged (bounded).
  void flush(dds_duration_t timeout) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> d_;
};

}  // namespace calib::sil
