#include "calib/app/task_node.hpp"

#include <csignal>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <tuple>
#include <type_traits>

#include "calib/app/heap_reservation.hpp"

namespace calib::app {

using dds::LinkRejectReason;
using dds::LinkState;

namespace {
constexpr dds_duration_t kLoopTimeout = DDS_MSECS(100);
constexpr double kMatchCheckPeriodS = 0.1;
}  // namespace

using dds::wall_now;

void TaskNode::log(const char* fmt, ...) const {
  if (!opt_.verbose) return;
  std::fputs("calib-task: ", stdout);
  va_list ap;
  va_start(ap, fmt);
  std::vfprintf(stdout, fmt, ap);
  va_end(ap);
  std::fputc('\n', stdout);
  std::fflush(stdout);
}

void TaskNode::count(LinkRejectReason r) {
  const int i = static_cast<int>(r);
  if (i > 0 && i < dds::kLinkRejectReasonCount) ++link_.rejected[i];
}

void TaskNode::set_state(LinkState s) {
  if (link_.state == s) return;
  link_.state = s;
  log("state %s (run 0x%08x)", dds::to_string(s), link_.run_id);
  publish_health();
}

bool TaskNode::init(const TaskNodeOptions& opt) {
  opt_ = opt;
  dds_return_t rc = node_.create(opt.domain, opt.security);
  if (!node_.participant().ok()) {
    std::fprintf(stderr, "calib-task: cannot create a participant on domain %d: %s\n", static_cast<int>(opt.domain),
                 dds_strretcode(rc));
    return false;
  }
  const dds::Participant& p = node_.participant();
  if (rc == DDS_RETCODE_OK) rc = dds::create_ports(p, r_cfg_, r_cat_, r_tick_, w_est_, w_health_, w_ack_);
  if (rc == DDS_RETCODE_OK) rc = std::apply([&](auto&... in) { return dds::create_ports(p, in.port...); }, inputs_);
  if (rc != DDS_RETCODE_OK) {
    std::fprintf(stderr, "calib-task: DDS entity creation failed: %s\n", dds_strretcode(rc));
    return false;
  }
  rc = create_waitsets();
  if (rc != DDS_RETCODE_OK) {
    std::fprintf(stderr, "calib-task: waitset attach failed: %s\n", dds_strretcode(rc));
    return false;
  }
  if (opt.tick_in_listener) {
    rc = install_tick_listener();  // it also stamps the tick's delivery when tracing
  } else if (opt.trace != nullptr) {
    rc = dds::install_delivery_stamp(r_tick_.reader.get(), opt.trace, dds::TracePoint::kTaskTickDelivered);
  }
  if (rc != DDS_RETCODE_OK) {
    std::fprintf(stderr, "calib-task: tick listener failed: %s\n", dds_strretcode(rc));
    return false;
  }
  if (opt.checkpoint_path != nullptr) {
    if (!store_.set_path(opt.checkpoint_path)) {
      std::fprintf(stderr, "calib-task: checkpoint path too long: %s\n", opt.checkpoint_path);
      return false;
    }
    load_checkpoint();
  }
  start_ = wall_now();
  last_activity_ = start_;
  log("ticks processed %s", opt.tick_in_listener ? "in the tick reader's listener (Cyclone's receive thread)"
                                                 : "in the loop's thread (--tick-in-loop)");
  return true;
}

dds_return_t TaskNode::create_waitsets() {
  // Loop mode: the tick wakes the loop. Listener mode: the listener takes the
  // tick, and wakes the loop through wake_ when it needs it; a read condition
  // of the tick on a waitset would wake the loop's thread on every tick for nothing.
  const bool listener = opt_.tick_in_listener;
  if (listener) {
    wake_ = dds::GuardCondition(node_.participant());
    if (!wake_.ok()) return wake_.error();
  }
  const dds::Entity& tick_or_wake = listener ? static_cast<const dds::Entity&>(wake_) : r_tick_.data;
  dds_return_t rc = std::apply(
      [&](const auto&... in) { return node_.attach({&r_cfg_.data, &r_cat_.data, &in.port.data..., &tick_or_wake}); },
      inputs_);
  if (rc != DDS_RETCODE_OK) return rc;
  tick_waitset_ = dds::WaitSet(node_.participant());
  if (!tick_waitset_.ok()) return tick_waitset_.error();
  const std::initializer_list<const dds::Entity*> conditions = {&r_cfg_.data, &r_cat_.data, &tick_or_wake,
                                                                &node_.guard()};
  dds_attach_t tag = 0;
  for (const dds::Entity* c : conditions) {
    rc = tick_waitset_.attach(*c, tag++);
    if (rc != DDS_RETCODE_OK) return rc;
  }
  return DDS_RETCODE_OK;
}

dds_return_t TaskNode::install_tick_listener() {
  dds_listener_t* l = dds_create_listener(this);  // at init: the only allocation, Cyclone's
  if (l == nullptr) return DDS_RETCODE_OUT_OF_RESOURCES;
  dds_lset_data_available(l, &TaskNode::on_tick_data);
  const dds_return_t rc = dds_set_listener(r_tick_.reader.get(), l);
  dds_delete_listener(l);  // the reader keeps its own copy
  listener_installed_ = rc == DDS_RETCODE_OK;
  return rc;
}

void TaskNode::remove_tick_listener() {
  if (!listener_installed_) return;
  // Cyclone's dds_set_listener waits for a listener call in progress to return.
  (void)dds_set_listener(r_tick_.reader.get(), nullptr);
  listener_installed_ = false;
}

void TaskNode::on_tick_data(dds_entity_t /*reader*/, void* node) { static_cast<TaskNode*>(node)->tick_listener(); }

void TaskNode::tick_listener() {
  if (opt_.listener_scope != nullptr) opt_.listener_scope(true);
  if (opt_.trace != nullptr) opt_.trace->stamp(dds::TracePoint::kTaskTickDelivered, 0, 0);
  {
    const std::lock_guard<std::mutex> lock(mu_);
    if (!stopping_) {
      trace(dds::TracePoint::kTaskWake, 0);  // the lock taken: the listener's "wake-up"
      listener_exit_ = take_and_step();
      stopping_ = listener_exit_.has_value();
      // A tick waiting for its samples: the loop waits on every input until it
      // is stepped. The end of the run: the loop exits. A run configured but
      // not yet READY (configured here, from a tick's wake): the loop's
      // housekeeping sends READY, as promptly as in loop mode, where every
      // tick wakes the loop.
      if (stopping_ || n_ticks_ > 0 || (configured_ && !ready_sent_)) (void)wake_.set(true);
    }
  }
  if (opt_.listener_scope != nullptr) opt_.listener_scope(false);
}

template <class Port, class Fn>
void TaskNode::drain(Port& port, Fn&& fn) {
  if (port.drain(fn) != DDS_RETCODE_OK) count(LinkRejectReason::kTakeError);
}

void TaskNode::poll_config() {
  drain(r_cfg_, [&](const calib_msg_CalibrationConfig& m, const dds_sample_info_t& info) {
    if (refuse_control("calib_config", m.run_id, dds::same_content(m, cfg_latest_), info.publication_handle,
                       cfg_writer_)) {
      return;
    }
    cfg_latest_ = m;
    cfg_latest_writer_ = info.publication_handle;
    have_cfg_ = true;
  });
  drain(r_cat_, [&](const calib_msg_MarkerCatalogue& m, const dds_sample_info_t& info) {
    if (refuse_control("calib_catalogue", m.run_id, dds::same_content(m, cat_latest_), info.publication_handle,
                       cat_writer_)) {
      return;
    }
    cat_latest_ = m;
    cat_latest_writer_ = info.publication_handle;
    have_cat_ = true;
  });
  try_configure();
}

bool TaskNode::refuse_control(const char* topic, std::uint32_t run, bool same, dds_instance_handle_t writer,
                              dds_instance_handle_t pinned) {
  if (!configured_) return false;  // no run to protect: the latest one is kept for try_configure
  if (same && writer == pinned) return true;  // a repeat of the run's own message: nothing to do
  const LinkRejectReason r = same ? LinkRejectReason::kForeignWriter : LinkRejectReason::kControlRefused;
  count(r);
  if (!refusal_logged_) {
    refusal_logged_ = true;
    log("%s of run 0x%08x refused (%s) while run 0x%08x is configured; further refusals only counted", topic, run,
        dds::to_string(r), link_.run_id);
  }
  return true;
}

bool TaskNode::refuse_writer(dds_instance_handle_t pinned, dds_instance_handle_t writer, const char* topic) {
  if (pinned == 0 || writer == pinned) return false;
  count(LinkRejectReason::kForeignWriter);
  if (!refusal_logged_) {
    refusal_logged_ = true;
    log("a second writer of %s for run 0x%08x refused (foreign_writer); further refusals only counted", topic,
        link_.run_id);
  }
  return true;
}

void TaskNode::try_configure() {
  if (!have_cfg_ || !have_cat_) return;
  const std::uint32_t run = cfg_latest_.run_id;
  if (cat_latest_.run_id != run) return;  // wait for the matching pair
  if (run == 0 || run == rejected_cfg_run_ || run == finished_run_) return;
  if (configured_) return;  // the run's config is fixed until it ends (refuse_control)
  if (try_resume()) return;
  if (run == finished_run_) return;  // the checkpoint says this run has ended: it is not played again

  dds::RunSetup setup;
  const char* why = "";
  Status s = dds::from_msg(cfg_latest_, setup, &why);
  const int n = s == Status::kOk ? dds::from_msg(cat_latest_, catalogue_, kMaxCatalogueEntries, &why) : -1;
  if (s == Status::kOk && n < 0) s = Status::kBadParameter;
  if (s == Status::kOk && static_cast<std::uint32_t>(n) != setup.catalogue_count) {
    s = Status::kBadParameter;
    why = "catalogue count is not the config's catalogue_count";
  }
  if (s == Status::kOk && (s = task_.init(dds::task_config(setup))) != Status::kOk) why = "CalibrationTask::init";
  if (s == Status::kOk && (s = task_.load_catalogue(catalogue_, n)) != Status::kOk) why = "load_catalogue";
  if (s != Status::kOk) {
    count(LinkRejectReason::kConfigRejected);
    rejected_cfg_run_ = run;
    log("configuration of run 0x%08x rejected: %s (%s)", run, to_string(s), why);
    publish_health();
    return;
  }
  start_run(run, setup.n_trackers, n, setup.camera.focal_length_m);
}

void TaskNode::start_run(std::uint32_t run, int n_trackers, int n_catalogue, double focal_length_m) {
  // A new run: everything of the previous one is dropped; its writers are pinned anew.
  configured_ = true;
  resumed_ = false;
  cfg_writer_ = cfg_latest_writer_;
  cat_writer_ = cat_latest_writer_;
  tick_writer_ = 0;
  refusal_logged_ = false;
  ready_sent_ = false;
  link_.run_id = run;
  link_.end_of_run = false;
  link_.last_tick_seq = 0;
  link_.estimate_sequence = task_.sequence();
  link_.ticks_incomplete = 0;
  for_each_input([&]<class S>(std::type_identity<S>) { input<S>().stage.clear(); });
  n_ticks_ = 0;
  last_queued_ = calib_msg_SimTick{};
  lossy_ = false;
  have_tick_ = false;
  last_activity_ = wall_now();
  char name[sizeof cfg_latest_.scenario];
  std::snprintf(name, sizeof name, "%s", cfg_latest_.scenario);
  log("run 0x%08x configured: scenario '%s', %d tracker(s), %d catalogue entries, f* = %.9g m", run, name,
      n_trackers, n_catalogue, focal_length_m);
  link_.state = LinkState::kCount;  // force the state report
  set_state(LinkState::kWaitingSim);
}

template <class Msg, int N>
void TaskNode::accept_sample(Stage<Msg, N>& stage, const Msg& m, dds_instance_handle_t writer, const char* topic) {
  if (!configured_) {
    count(LinkRejectReason::kNotConfigured);
    return;
  }
  if (m.run_id != link_.run_id) {
    count(LinkRejectReason::kForeignRun);
    return;
  }
  if (refuse_writer(stage.writer, writer, topic)) return;
  if (m.seq <= stage.received) {
    count(LinkRejectReason::kStaleSample);
    return;
  }
  // The sim publishes at most N samples of a topic per tick (sil::check_capacities):
  // further ahead is no loss but a forgery, and adopting it would make every later sample stale.
  if (std::uint64_t{m.seq} > std::uint64_t{stage.received} + static_cast<std::uint64_t>(N)) {
    count(LinkRejectReason::kSequenceJump);
    return;
  }
  if (m.seq != stage.received + 1) {
    count(LinkRejectReason::kSequenceGap);
    lossy_ = true;
  }
  stage.writer = writer;
  stage.received = m.seq;
  if (dds::samples_in(m) == 0) {  // the pinned writer's, in sequence, but carrying nothing: lost content
    count(LinkRejectReason::kMalformedBatch);
    lossy_ = true;
    return;
  }
  if (stage.n == N) {
    count(LinkRejectReason::kStagingOverflow);
    lossy_ = true;
    return;
  }
  stage.items[stage.n++] = m;
}

void TaskNode::drain_inputs() {
  for_each_input([&]<class S>(std::type_identity<S>) {
    Input<S>& in = input<S>();
    drain(in.port, [&](const dds::MsgOf<S>& m, const dds_sample_info_t& info) {
      accept_sample(in.stage, m, info.publication_handle, dds::topic_name(dds::TopicOf<dds::MsgOf<S>>::id));
      if constexpr (std::is_same_v<S, MarkerCentroid>) maybe_crash(CrashPoint::Where::kCentroid, in.stage.received);
    });
  });
}

void TaskNode::drain_ticks() {
  drain(r_tick_, [&](const calib_msg_SimTick& t, const dds_sample_info_t& info) {
    queue_tick(t, info.publication_handle);
  });
}

bool TaskNode::counts_plausible(const calib_msg_SimTick& t) const {
  return all_inputs([&]<class S>(std::type_identity<S>) {
    const std::uint32_t now = t.*dds::InputWire<S>::announced;
    const std::uint32_t before = last_queued_.*dds::InputWire<S>::announced;
    // Unsigned: a count that goes back wraps to a growth far beyond the staging.
    return now - before <= static_cast<std::uint32_t>(dds::InputWire<S>::staging);
  });
}

void TaskNode::queue_tick(const calib_msg_SimTick& t, dds_instance_handle_t writer) {
  if (!configured_) {
    count(LinkRejectReason::kNotConfigured);
    return;
  }
  if (t.run_id != link_.run_id) {
    count(LinkRejectReason::kForeignRun);
    return;
  }
  if (refuse_writer(tick_writer_, writer, "calib_sim_tick")) return;
  if (t.seq <= last_queued_.seq) {  // a repeat or older tick: dropped
    count(LinkRejectReason::kTickOutOfOrder);
    return;
  }
  // Lock-step: the sim sends tick k + 1 only after the ack of tick k, so a
  // skipped seq, counts going back or growing past the staging are not the sim's.
  if (t.seq != last_queued_.seq + 1 || !counts_plausible(t)) {
    count(LinkRejectReason::kSequenceJump);
    return;
  }
  if (n_ticks_ == dds::kStageTicks) {
    count(LinkRejectReason::kTickQueueFull);
    return;
  }
  if (n_ticks_ == 0) tick_pending_since_ = wall_now();
  ticks_[n_ticks_++] = t;
  tick_writer_ = writer;
  last_queued_ = t;
}

bool TaskNode::tick_complete(const calib_msg_SimTick& t) const {
  return all_inputs([&]<class S>(std::type_identity<S>) {
    return input<S>().stage.received >= t.*dds::InputWire<S>::announced;
  });
}

namespace {
// Feeds the staged samples with seq <= up_to, in order, and drops them from the stage.
template <class Stage, class Feed>
void feed_prefix(Stage& stage, std::uint32_t up_to, Feed&& feed) {
  int k = 0;
  while (k < stage.n && stage.items[k].seq <= up_to) feed(stage.items[k++]);
  for (int i = k; i < stage.n; ++i) stage.items[i - k] = stage.items[i];
  stage.n -= k;
}
}  // namespace

void TaskNode::feed_tick(const calib_msg_SimTick& t) {
  // The order of sim/playback.hpp deliver_until: the inputs in list order,
  // announced as the tick's (a sample stamped far after it is refused).
  task_.begin_tick(t.t);
  const TaskSink sink{task_};
  for_each_input([&]<class S>(std::type_identity<S>) {
    feed_prefix(input<S>().stage, t.*dds::InputWire<S>::announced,
                [&](const dds::MsgOf<S>& m) { dds::for_each_sample(m, sink); });
  });
}

void TaskNode::process_tick(const calib_msg_SimTick& t, bool complete) {
  feed_tick(t);
  const Status s = task_.step(t.t);
  trace(dds::TracePoint::kTaskStepped, t.seq);
  link_.last_tick_seq = t.seq;
  if (t.last) link_.end_of_run = true;
  maybe_crash(CrashPoint::Where::kStepped, t.seq);
  // Saved before any output of the tick: a restart from it resends nothing the
  // task has not stepped, and republishes the estimate (try_resume).
  save_checkpoint(t);
  maybe_crash(CrashPoint::Where::kSaved, t.seq);
  if (task_.has_new_estimate()) {
    dds::to_msg(task_.estimate(), link_.run_id, t.seq, est_msg_);
    if (w_est_.write(est_msg_) != DDS_RETCODE_OK) count(LinkRejectReason::kWriteError);
    link_.estimate_sequence = task_.sequence();
    trace(dds::TracePoint::kTaskEstimateWritten, t.seq);
  }
  dds::AckStatus status = dds::AckStatus::kOk;
  if (!complete || lossy_) {
    status = dds::AckStatus::kIncomplete;
    ++link_.ticks_incomplete;
  } else if (s != Status::kOk) {
    status = dds::AckStatus::kStepRejected;
  }
  lossy_ = false;
  // The ack before the health: the sim waits for the ack only, and the health
  // write (the largest sample) then overlaps the sim's next tick instead of
  // lying on the round trip (docs/performance.md "DDS path breakdown").
  (void)send_ack(t.seq, status);
  trace(dds::TracePoint::kTaskAckWritten, t.seq);
  const double wall = wall_now();
  last_tick_wall_ = wall;
  last_activity_ = wall;
  have_tick_ = true;
  if (t.last) {
    finished_at_ = wall;
    link_.state = LinkState::kFinished;
    log("end of run 0x%08x: %u ticks, estimate %u, %u marker updates (%u accepted), %u incomplete ticks",
        link_.run_id, t.seq, task_.sequence(), task_.estimate().markers_processed, task_.estimate().accepted,
        link_.ticks_incomplete);
    // The process's heap (Cyclone's, all of it: ours is static) for the soak's account.
    const HeapAccount heap = heap_account();
    log("heap 0x%08x: %zu kB in use of %zu kB, %zu kB mapped apart, %ld page faults since start", link_.run_id,
        heap.in_use_bytes / 1024, heap.arena_bytes / 1024, heap.mapped_bytes / 1024, heap.minor_faults);
  } else if (link_.state != LinkState::kRunning) {
    link_.state = LinkState::kRunning;
    log("state %s (run 0x%08x)", dds::to_string(link_.state), link_.run_id);
  }
  publish_health();
  trace(dds::TracePoint::kTaskHealthWritten, t.seq);
}

bool TaskNode::send_ack(std::uint32_t seq, dds::AckStatus status) {
  ack_msg_.run_id = link_.run_id;
  ack_msg_.seq = seq;
  ack_msg_.status = static_cast<std::uint8_t>(status);
  ack_msg_.estimate_sequence = task_.sequence();
  if (w_ack_.write(ack_msg_) == DDS_RETCODE_OK) return true;
  count(LinkRejectReason::kWriteError);
  return false;
}

std::size_t TaskNode::checkpoint_size() const { return sizeof(NodeResume) + task_.state_size(); }

void TaskNode::load_checkpoint() {
  static_assert(std::is_trivially_copyable_v<NodeResume>, "NodeResume is stored as bytes");
  CheckpointLoad c = store_.load(kCheckpointFormat, checkpoint_size());
  if (c == CheckpointLoad::kValid) {
    std::memcpy(&resume_, store_.payload(), sizeof resume_);
    const std::uint32_t run = resume_.link.run_id;
    const bool consistent = run != 0 && resume_.cfg.run_id == run && resume_.cat.run_id == run &&
                            resume_.last_stepped.run_id == run && resume_.last_stepped.seq == resume_.link.last_tick_seq;
    if (!consistent) c = CheckpointLoad::kCorrupt;
  }
  link_.checkpoint_load = static_cast<std::uint8_t>(c);
  resume_pending_ = c == CheckpointLoad::kValid;
  if (resume_pending_) {
    log("checkpoint %s: run 0x%08x after tick %u, estimate %u; resumed when the sim plays that run",
        store_.path(), resume_.link.run_id, resume_.last_stepped.seq, resume_.link.estimate_sequence);
  } else if (c == CheckpointLoad::kMissing) {
    log("checkpoint %s: none yet, cold start", store_.path());
  } else {
    std::fprintf(stderr, "calib-task: checkpoint %s refused (%s): cold start\n", store_.path(), to_string(c));
  }
}

bool TaskNode::try_resume() {
  if (!resume_pending_) return false;
  resume_pending_ = false;
  const NodeResume& r = resume_;
  const char* why = nullptr;
  if (cfg_latest_.run_id != r.link.run_id) {
    why = "the sim plays another run";
  } else if (r.link.end_of_run) {
    why = "its run had ended";
    finished_run_ = r.link.run_id;
  } else if (!dds::same_content(cfg_latest_, r.cfg) || !dds::same_content(cat_latest_, r.cat)) {
    why = "the run's configuration or catalogue differs";
  } else if (task_.restore_state(store_.payload() + sizeof(NodeResume), task_.state_size()) != Status::kOk) {
    why = "the task's state was refused";
  }
  if (why != nullptr) {
    link_.checkpoint_load = static_cast<std::uint8_t>(CheckpointLoad::kAbandoned);
    log("checkpoint of run 0x%08x not resumed: %s; cold start", r.link.run_id, why);
    return false;
  }
  const TaskConfig& c = task_.config();
  start_run(r.link.run_id, c.num_trackers, task_.health().catalogue_size, c.onboard.camera.focal_length_m);
  // The link continues where the checkpoint left it: counters, and the
  // sequence numbers the sim resends from.
  std::memcpy(link_.rejected, r.link.rejected, sizeof link_.rejected);
  link_.ticks_incomplete = r.link.ticks_incomplete;
  link_.last_tick_seq = r.last_stepped.seq;
  link_.resumed_at_tick = r.last_stepped.seq;
  link_.estimate_sequence = task_.sequence();
  link_.checkpoint_writes = r.link.checkpoint_writes;
  link_.checkpoint_write_errors = r.link.checkpoint_write_errors;
  for_each_input([&]<class S>(std::type_identity<S>) {
    input<S>().stage.received = r.last_stepped.*dds::InputWire<S>::announced;
  });
  last_queued_ = r.last_stepped;
  resumed_ = true;
  log("run 0x%08x resumed after tick %u: estimate %u, %u marker updates", link_.run_id, link_.last_tick_seq,
      task_.sequence(), task_.estimate().markers_processed);
  return true;
}

void TaskNode::save_checkpoint(const calib_msg_SimTick& t) {
  if (!store_.enabled()) return;
  ++link_.checkpoint_writes;
  resume_.cfg = cfg_latest_;
  resume_.cat = cat_latest_;
  resume_.last_stepped = t;
  resume_.link = link_;
  std::memcpy(store_.payload(), &resume_, sizeof resume_);
  const std::size_t n = task_.save_state(store_.payload() + sizeof resume_, CheckpointStore::kPayloadCapacity - sizeof resume_);
  if (n == 0 || !store_.save(kCheckpointFormat, sizeof resume_ + n)) {
    ++link_.checkpoint_write_errors;
    if (link_.checkpoint_write_errors == 1) std::fprintf(stderr, "calib-task: cannot save checkpoint %s\n", store_.path());
  }
}

void TaskNode::maybe_crash(CrashPoint::Where where, std::uint32_t at) const {
  // `at` is the tick seq, or for kCentroid the centroid's seq.
  const CrashPoint& c = opt_.crash;
  if (c.where != where || at != (where == CrashPoint::Where::kCentroid ? c.centroid : c.tick)) return;
  log("CALIB_TASK_CRASH_AT: killing this process (%s %u)", where == CrashPoint::Where::kCentroid ? "centroid" : "tick",
      at);
  std::raise(SIGKILL);
}

void TaskNode::update_matches() {
  // Every input reader: configuration, catalogue, tick and the sensor inputs.
  std::uint32_t matched = 0;
  for (const std::int32_t n : {r_cfg_.reader.matched(), r_cat_.reader.matched(), r_tick_.reader.matched()}) {
    if (n > 0) ++matched;
  }
  for_each_input([&]<class S>(std::type_identity<S>) {
    if (input<S>().port.reader.matched() > 0) ++matched;
  });
  const std::int32_t readers = w_est_.writer.matched();
  const std::uint32_t est = readers > 0 ? static_cast<std::uint32_t>(readers) : 0u;
  const bool changed = matched != link_.input_writers_matched || est != link_.estimate_readers;
  link_.input_writers_matched = matched;
  link_.estimate_readers = est;
  if (changed) publish_health();
}

void TaskNode::maybe_send_ready() {
  if (!configured_ || ready_sent_) return;
  // Every input the sim writes must have matched a writer before the sim starts.
  const bool matched = r_tick_.reader.matched() > 0 && all_inputs([&]<class S>(std::type_identity<S>) {
    return input<S>().port.reader.matched() > 0;
  });
  if (!matched) return;
  if (resumed_) {
    // The estimate of the last tick may not have gone out before the reset.
    if (task_.sequence() > 0) {
      dds::to_msg(task_.estimate(), link_.run_id, link_.last_tick_seq, est_msg_);
      if (w_est_.write(est_msg_) != DDS_RETCODE_OK) count(LinkRejectReason::kWriteError);
    }
    if (!send_ack(link_.last_tick_seq, dds::AckStatus::kResumed)) return;
  } else if (!send_ack(0, dds::AckStatus::kReady)) {
    return;
  }
  ready_sent_ = true;
  set_state(LinkState::kReady);
}

void TaskNode::publish_health() {
  const double wall = wall_now();
  link_.seconds_since_tick = wall - (have_tick_ ? last_tick_wall_ : start_);
  ++link_.seq;
  dds::to_msg(task_.health(), link_, health_msg_);
  if (w_health_.write(health_msg_) != DDS_RETCODE_OK) count(LinkRejectReason::kWriteError);
  last_health_ = wall;
}

void TaskNode::flush_outputs(dds_duration_t timeout) const {
  (void)w_est_.writer.wait_for_acks(timeout);
  (void)w_health_.writer.wait_for_acks(timeout);
  (void)w_ack_.writer.wait_for_acks(timeout);
}

ExitReason TaskNode::shut_down(int signal_number) {
  link_.state = LinkState::kShutdown;
  log("signal %d: shutting down", signal_number);
  publish_health();
  return ExitReason::kSignal;
}

std::optional<ExitReason> TaskNode::step_ticks() {
  const double wall = wall_now();
  while (n_ticks_ > 0) {
    const bool complete = tick_complete(ticks_[0]);
    if (!complete && wall - tick_pending_since_ < opt_.sample_wait_s) break;
    if (!complete) log("tick %u: samples missing after %.1f s, stepping without them", ticks_[0].seq, opt_.sample_wait_s);
    const calib_msg_SimTick t = ticks_[0];
    for (int i = 1; i < n_ticks_; ++i) ticks_[i - 1] = ticks_[i];
    --n_ticks_;
    tick_pending_since_ = wall;
    process_tick(t, complete);
    if (!t.last) continue;
    if (opt_.serve) {
      configured_ = false;  // the next run comes with a new configuration
      finished_run_ = link_.run_id;
      break;
    }
    if (opt_.linger_s <= 0.0) return ExitReason::kEndOfRun;
    log("lingering %.1f s (transient-local estimate and health stay available)", opt_.linger_s);
  }
  return std::nullopt;
}

std::optional<ExitReason> TaskNode::housekeeping() {
  const double wall = wall_now();
  if (wall - last_match_check_ >= kMatchCheckPeriodS) {
    last_match_check_ = wall;
    update_matches();
    maybe_send_ready();
  }
  if (link_.state == LinkState::kFinished && !opt_.serve && opt_.linger_s > 0.0 &&
      wall - finished_at_ >= opt_.linger_s) {
    return ExitReason::kEndOfRun;
  }
  const double since_tick = wall - (have_tick_ ? last_tick_wall_ : start_);
  if (link_.state == LinkState::kRunning && since_tick > opt_.stall_s) set_state(LinkState::kStalled);
  const bool waiting = link_.state != LinkState::kFinished || opt_.serve;
  if (waiting && opt_.idle_timeout_s > 0.0 && wall - last_activity_ > opt_.idle_timeout_s) {
    log("no tick for %.1f s: idle timeout", wall - last_activity_);
    link_.state = LinkState::kIdleTimeout;
    publish_health();
    return ExitReason::kIdleTimeout;
  }
  if (wall - last_health_ >= opt_.health_period_s) publish_health();
  return std::nullopt;
}

std::optional<ExitReason> TaskNode::serve_wake(const dds::SignalWatcher& signals) {
  trace(dds::TracePoint::kTaskWake, 0);
  if (signals.requested() || node_.guard().triggered()) return shut_down(signals.signal_number());
  if (listener_exit_) return listener_exit_;
  if (opt_.tick_in_listener) (void)wake_.set(false);
  std::optional<ExitReason> exit = take_and_step();
  if (!exit) exit = housekeeping();
  return exit;
}

std::optional<ExitReason> TaskNode::take_and_step() {
  poll_config();
  drain_inputs();
  const std::uint32_t queued_before = last_queued_.seq;
  drain_ticks();
  if (last_queued_.seq != queued_before) trace(dds::TracePoint::kTaskDrained, last_queued_.seq);
  return step_ticks();
}

ExitReason TaskNode::finish(ExitReason why) {
  remove_tick_listener();
  // End of run: up to 2 s for the readers' acknowledgements; signal and idle timeout: 0.5 s.
  if (why == ExitReason::kEndOfRun) flush_outputs(DDS_SECS(2));
  if (why == ExitReason::kSignal || why == ExitReason::kIdleTimeout) flush_outputs(DDS_MSECS(500));
  return why;
}

ExitReason TaskNode::run(const dds::SignalWatcher& signals) {
  bool tick_waiting = false;  // n_ticks_ > 0, read under mu_
  {
    const std::lock_guard<std::mutex> lock(mu_);
    publish_health();
  }
  for (;;) {
    // No tick waiting for its samples: wake on a control message (loop mode:
    // or a tick; its samples, written before it, are in their readers by
    // then), not on every sample; a tick waiting for samples: wake on anything.
    // In listener mode a tick queued incomplete after the last wake sets wake_,
    // which both waitsets hold.
    const dds::WaitSet& ws = tick_waiting ? node_.waitset() : tick_waitset_;
    const dds_return_t rc = ws.wait(kLoopTimeout);
    std::optional<ExitReason> exit;
    {
      const std::lock_guard<std::mutex> lock(mu_);
      if (rc < 0) {
        std::fprintf(stderr, "calib-task: waitset wait failed: %s\n", dds_strretcode(rc));
        exit = ExitReason::kError;
      } else {
        exit = serve_wake(signals);
      }
      if (exit) stopping_ = true;
      tick_waiting = n_ticks_ > 0;
    }
    if (exit) return finish(*exit);
  }
}

}  // namespace calib::app
