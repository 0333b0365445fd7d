#pragma once
// calib-task's DDS node: the flight CalibrationTask behind the rig's topics.
//
// One waitset loop (no other threads but Cyclone's and the signal watcher),
// and by default the tick's work in the tick reader's data-available listener
// (Cyclone's receive thread; TaskNodeOptions::tick_in_listener):
//   - CalibrationConfig + MarkerCatalogue of a run (transient-local) -> init
//     the task and load the catalogue; while the run is configured its config
//     and catalogue are fixed (another run_id or content is refused, counted
//     control_refused) until it ends (--serve: the next run_id is accepted);
//   - per input topic the first writer whose sample of the run was accepted
//     is pinned; samples of other writers are refused (foreign_writer), as
//     are sequence numbers beyond what the sim can have published
//     (sequence_jump), see docs/dds.md "Rogue writers";
//   - once every input reader has matched a writer: TickAck(seq 0, READY);
//   - sensor samples are taken into preallocated staging arrays (in seq order);
//   - a SimTick is processed only when the samples it announces (cumulative
//     counts) have all been received, or after --sample-wait-s (then counted as
//     incomplete): the inputs (calib/task/input_channels.hpp) are fed in list
//     order, each in publication order, then step(tick); a new estimate is published, then the ack, then health;
//   - listener mode (the default): a tick is drained, stepped and answered
//     (estimate, ack, health) in the data-available listener of the tick
//     reader, on Cyclone's receive thread that delivered it, under the node's
//     mutex; no hand-off to the loop's thread. The loop keeps the rest: config
//     and catalogue, READY, housekeeping, shutdown, and a tick that found its
//     samples incomplete (the listener wakes the loop, which then waits on
//     every sample input until the tick is stepped). Loop mode: the loop's
//     thread does the tick's work too;
//   - while no tick waits for its samples the loop waits on config and
//     catalogue (and in loop mode the tick) only (the samples, written before
//     their tick, are already in their readers when it comes); while one
//     waits, on every input;
//   - health is also published on every state change and every health period,
//     so a stalled or idle task keeps reporting.
// Exits at the end of the run (SimTick.last) unless serving, after an optional
// linger; on SIGINT/SIGTERM; or after --idle-timeout-s without a tick.
//
// Flight rules: no exceptions, no heap after init() (takes into preallocated
// buffers; Cyclone's own internals may allocate), errors as values, every
// rejected sample counted on the health topic (TaskHealth.link_rejected and
// the task's own counters). The wall clock is used only for the timeouts and
// the health report, never by the calibration.
#include <cstdint>
#include <mutex>
#include <optional>

#include "calib_topics.h"
#include "calib/app/checkpoint_store.hpp"
#include "calib/dds/convert.hpp"
#include "calib/dds/inputs.hpp"
#include "calib/dds/node.hpp"
#include "calib/dds/protocol.hpp"
#include "calib/dds/signals.hpp"
#include "calib/dds/trace.hpp"
#include "calib/task/calibration_task.hpp"

namespace calib::app {

// Test hook (CALIB_TASK_CRASH_AT, docs/reliability.md "Warm restart"): the
// process kills itself with SIGKILL at one point of one tick, as a reset would,
// so the restart tests can cut a run exactly there.
struct CrashPoint {
  enum class Where : std::uint8_t {
    kNever,
    kCentroid,  // on staging the run's `centroid`-th centroid batch (wire seq), before its tick is stepped
    kStepped,   // tick `tick` stepped, its checkpoint not yet saved
    kSaved,     // tick `tick` saved, no output of it written yet
  };
  Where where{Where::kNever};
  std::uint32_t tick{0};      // kStepped, kSaved
  std::uint32_t centroid{0};  // kCentroid
};

// The format of the checkpoint payload: the node's part (NodeResume) then the
// task's image. Bump it whenever either layout changes.
inline constexpr std::uint32_t kCheckpointFormat = 8;  // 2: the GPS plausibility anchor; 3: the observer's states in use, the held precession-nutation; 4: the random-walk tuning and the calibrator's clock (docs/tracking.md); 5: the marker-pair check (its config, the inconsistent_pair counters); 6: the motion-state tuning (OnboardConfig::motion) and the recovery (its config, log, counters; docs/reliability.md); 7: the config message's random walk per axis; 8: centroid batches (the staged seqs count batches; link reason malformed_batch)

struct TaskNodeOptions {
  dds_domainid_t domain{0};
  double idle_timeout_s{60.0};   // exit when no tick came for this long (0: never)
  double stall_s{2.0};           // report LinkState::kStalled after this long without a tick mid-run
  double sample_wait_s{5.0};     // bound of the wait for the samples a tick announces
  double health_period_s{1.0};   // health is published at least this often
  double linger_s{0.0};          // after the end of a run, keep serving (transient-local data) this long
  bool serve{false};             // after the end of a run, wait for the next one instead of exiting
  bool verbose{true};
  dds::SecurityIdentity security{nullptr, dds::SecurityRole::kTask};  // --security DIR (docs/security.md)
  const char* checkpoint_path{nullptr};  // --checkpoint FILE: warm restart (null: none)
  CrashPoint crash{};
  dds::LatencyTrace* trace{nullptr};     // CALIB_DDS_TRACE: stamps of the tick's path (null: off, the default)
  // Ticks are drained, stepped and answered in the tick reader's
  // data-available listener (Cyclone's receive thread); false (--tick-in-loop):
  // in the waitset loop's thread, as before (docs/dds.md "Latency").
  bool tick_in_listener{true};
  // Test hook: called with true on entering the listener's body (our code on
  // Cyclone's thread) and with false on leaving it (tests/dds/test_task_node_no_heap.cpp).
  void (*listener_scope)(bool entering){nullptr};
};

enum class ExitReason : std::uint8_t { kEndOfRun, kSignal, kIdleTimeout, kError };

class TaskNode {
 public:
  // Creates every DDS entity. False on failure (the reason is printed).
  bool init(const TaskNodeOptions& opt);
  [[nodiscard]] dds_entity_t guard() const { return node_.guard().get(); }
  // The loop; returns when the node should exit.
  ExitReason run(const dds::SignalWatcher& signals);
  // Last link counters (for the exit message).
  [[nodiscard]] const dds::LinkHealth& link() const { return link_; }
  [[nodiscard]] const CalibrationTask& task() const { return task_; }

 private:
  template <class Msg, int N>
  struct Stage {
    Msg items[N]{};
    int n{0};
    std::uint32_t received{0};        // highest seq received in order
    dds_instance_handle_t writer{0};  // the run's writer of the topic (0: none yet)
    void clear() {
      n = 0;
      received = 0;
      writer = 0;
    }
  };
  // One input on the wire: its reader and its staging (calib/dds/inputs.hpp).
  template <class Sample>
  struct Input {
    using Wire = dds::InputWire<Sample>;
    dds::ReaderPort<typename Wire::Msg, Wire::take_batch> port;
    Stage<typename Wire::Msg, Wire::staging> stage;
  };
  template <class Sample>
  Input<Sample>& input() {
    return std::get<Input<Sample>>(inputs_);
  }
  template <class Sample>
  const Input<Sample>& input() const {
    return std::get<Input<Sample>>(inputs_);
  }

  // The loop's two waitsets (node_'s: every input; tick_waitset_: no sensor
  // input); in listener mode neither has the tick, both have wake_.
  dds_return_t create_waitsets();
  dds_return_t install_tick_listener();
  // Waits for a running listener call to end; none starts after it.
  void remove_tick_listener();
  static void on_tick_data(dds_entity_t reader, void* node);
  // The listener's body: take_and_step, without the loop's housekeeping.
  void tick_listener();
  // The work of a wake, the loop's and the listener's alike (under mu_):
  // config and catalogue, every input drained, the ticks queued, the complete
  // ones stepped and answered. An exit reason when the run ended.
  std::optional<ExitReason> take_and_step();
  // One wake of the loop (under mu_): an exit reason when it is time to go.
  std::optional<ExitReason> serve_wake(const dds::SignalWatcher& signals);
  // Ends the run's outputs for an exit: the listener removed, then the
  // bounded wait for acknowledgements (never under mu_: Cyclone's receive
  // thread, which the listener may hold waiting for mu_, takes the acks).
  ExitReason finish(ExitReason why);
  void count(dds::LinkRejectReason r);
  // A port's drain with take errors counted.
  template <class Port, class Fn>
  void drain(Port& port, Fn&& fn);
  void set_state(dds::LinkState s);
  void poll_config();
  // True when a config or catalogue must not be stored: a run is configured
  // and the message would change it (counted control_refused) or repeats it
  // from another writer (foreign_writer).
  bool refuse_control(const char* topic, std::uint32_t run, bool same, dds_instance_handle_t writer,
                      dds_instance_handle_t pinned);
  // True (counted foreign_writer) when a topic's writer is pinned for the run and this is another one.
  bool refuse_writer(dds_instance_handle_t pinned, dds_instance_handle_t writer, const char* topic);
  void try_configure();
  void start_run(std::uint32_t run, int n_trackers, int n_catalogue, double focal_length_m);
  // Warm restart: what the node keeps of a run besides the task's state.
  struct NodeResume {
    calib_msg_CalibrationConfig cfg;
    calib_msg_MarkerCatalogue cat;
    calib_msg_SimTick last_stepped;  // its seq and cumulative sample counts
    dds::LinkHealth link;
  };
  [[nodiscard]] std::size_t checkpoint_size() const;
  void load_checkpoint();
  // True when the configured run is the checkpoint's and it was resumed.
  bool try_resume();
  void save_checkpoint(const calib_msg_SimTick& t);
  void maybe_crash(CrashPoint::Where where, std::uint32_t at) const;
  template <class Msg, int N>
  void accept_sample(Stage<Msg, N>& stage, const Msg& m, dds_instance_handle_t writer, const char* topic);
  void drain_inputs();
  void drain_ticks();
  // The tick's cumulative counts against the last queued tick's: none goes
  // back, none grows by more than its staging (the sim plays only runs that fit).
  bool counts_plausible(const calib_msg_SimTick& t) const;
  void queue_tick(const calib_msg_SimTick& t, dds_instance_handle_t writer);
  bool tick_complete(const calib_msg_SimTick& t) const;
  // Steps the queued ticks whose samples are complete (or waited for long
  // enough). An exit reason when the run ended and the node should exit.
  std::optional<ExitReason> step_ticks();
  void process_tick(const calib_msg_SimTick& t, bool complete);
  // Feeds the tick's staged samples to the task, the inputs in list order.
  void feed_tick(const calib_msg_SimTick& t);
  // Discovery, linger, stall, idle timeout and the health period; an exit reason when it is time to go.
  std::optional<ExitReason> housekeeping();
  ExitReason shut_down(int signal_number);  // the last health; finish() flushes
  void maybe_send_ready();
  void update_matches();
  void publish_health();
  bool send_ack(std::uint32_t seq, dds::AckStatus status);  // false (counted) if the write failed
  void flush_outputs(dds_duration_t timeout) const;
  // A stamp of the tick's path when tracing (opt_.trace), else nothing.
  void trace(dds::TracePoint p, std::uint32_t seq) const {
    if (opt_.trace != nullptr) opt_.trace->stamp(p, link_.run_id, seq);
  }
  void log(const char* fmt, ...) const __attribute__((format(printf, 2, 3)));

  TaskNodeOptions opt_{};

  // Entities: the node's participant first (deleted last).
  dds::NodeCore node_;
  dds::ReaderPort<calib_msg_CalibrationConfig, 1> r_cfg_;
  dds::ReaderPort<calib_msg_MarkerCatalogue, 1> r_cat_;
  dds::ReaderPort<calib_msg_SimTick, dds::kStageTicks> r_tick_;
  PerInput<Input> inputs_;
  dds::WriterPort<calib_msg_CalibrationEstimate> w_est_;
  dds::WriterPort<calib_msg_TaskHealth> w_health_;
  dds::WriterPort<calib_msg_TickAck> w_ack_;
  // The loop's waitset while no tick waits for its samples: config, catalogue,
  // tick and the guard, not the sensor inputs (node_'s waitset has them all).
  dds::WaitSet tick_waitset_;
  // Listener mode: set by the listener to wake the loop (a tick waits for
  // its samples, or the run ended and the node should exit).
  dds::GuardCondition wake_;

  // The loop's thread and the listener's (Cyclone's receive thread) share
  // everything below; each holds mu_ for its whole work.
  std::mutex mu_;
  bool listener_installed_{false};
  bool stopping_{false};                       // the node is exiting: the listener does nothing
  std::optional<ExitReason> listener_exit_{};  // the listener ended the run: the loop returns it

  calib_msg_SimTick ticks_[dds::kStageTicks]{};
  int n_ticks_{0};
  double tick_pending_since_{0.0};
  bool lossy_{false};  // a sample was lost or dropped since the last tick

  // The latest config and catalogue (while a run is configured: the run's) and their writers.
  calib_msg_CalibrationConfig cfg_latest_{};
  dds_instance_handle_t cfg_latest_writer_{0};
  bool have_cfg_{false};
  calib_msg_MarkerCatalogue cat_latest_{};
  dds_instance_handle_t cat_latest_writer_{0};
  bool have_cat_{false};
  // Writers pinned for the configured run (docs/dds.md "Rogue writers"); the
  // sensor topics' are in their Stage.
  dds_instance_handle_t cfg_writer_{0};
  dds_instance_handle_t cat_writer_{0};
  dds_instance_handle_t tick_writer_{0};
  bool refusal_logged_{false};  // a rogue's refusals are logged once per run, then only counted
  std::uint32_t rejected_cfg_run_{0};
  std::uint32_t finished_run_{0};  // serving: a finished run is not configured again
  CatalogueEntry catalogue_[kMaxCatalogueEntries]{};

  CalibrationTask task_{};
  CheckpointStore store_;
  NodeResume resume_{};        // a loaded checkpoint's (resume_pending_), or the next save's
  bool resume_pending_{false};
  bool resumed_{false};        // the configured run was resumed: its READY is a RESUMED ack
  bool configured_{false};
  bool ready_sent_{false};
  dds::LinkHealth link_{};
  calib_msg_SimTick last_queued_{};  // seq and counts of the last tick queued in this run

  calib_msg_CalibrationEstimate est_msg_{};
  calib_msg_TaskHealth health_msg_{};
  calib_msg_TickAck ack_msg_{};

  double start_{0.0};
  double last_activity_{0.0};   // start, configuration or last tick
  double last_tick_wall_{0.0};
  bool have_tick_{false};
  double last_health_{-1e300};
  double last_match_check_{-1e300};
  double finished_at_{0.0};
};

}  // namespace calib::app
