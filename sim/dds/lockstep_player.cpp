#include "calib/sim/dds/lockstep_player.hpp"

#include <algorithm>
#include <cstdio>
#include <mutex>
#include <optional>
#include <random>
#include <stdexcept>
#include <tuple>
#include <unistd.h>

#include "calib/dds/convert.hpp"
#include "calib/dds/inputs.hpp"
#include "calib/dds/node.hpp"
#include "calib/dds/protocol.hpp"
#include "calib/dds/security.hpp"
#include "calib/sim/dds/operator_process.hpp"

namespace calib::sil {

namespace {
std::uint32_t draw_run_id() {
  static std::mt19937 gen(std::random_device{}() ^ (static_cast<std::uint32_t>(getpid()) << 8));
  std::uint32_t id = 0;
  while (id == 0) id = static_cast<std::uint32_t>(gen());
  return id;
}

void check(dds_return_t rc, const char* what) {
  if (rc != DDS_RETCODE_OK) throw std::runtime_error(std::string(what) + ": " + dds_strretcode(rc));
}

// One input on the wire: its writer.
template <class Sample>
struct Output {
  dds::WriterPort<dds::MsgOf<Sample>> port;
};
}  // namespace

struct LockStepPlayer::Impl {
  dds::NodeCore node;
  PerInput<Output> outputs;
  dds::WriterPort<calib_msg_SimTick> w_tick;
  dds::WriterPort<calib_msg_CalibrationConfig> w_cfg;  // plain runs only
  dds::WriterPort<calib_msg_MarkerCatalogue> w_cat;    // plain runs only
  dds::WriterPort<calib_msg_Truth> w_truth;
  dds::WriterPort<calib_msg_ExposureTruth> w_exposure_truth;
  dds::ReaderPort<calib_msg_TickAck, 16> r_ack;
  dds::ReaderPort<calib_msg_TaskHealth, 8> r_health;
  // wait_ack's waitset: the ack and the guard, not the health (node's waitset
  // has both, for wait_ready). The task writes a tick's health after its ack;
  // a health arriving while the player waits for the next ack would wake it
  // for nothing (docs/performance.md "DDS path breakdown").
  dds::WaitSet ack_ws;
  // Ack-listener mode: the listener sets `wake` when it hands back to the
  // calling thread, whose waits then sleep on listener_ws (wake + the guard).
  dds::GuardCondition wake;
  dds::WaitSet listener_ws;
  bool listener_on{false};
  // Everything below (the cursor, the packer's counts, ...) is shared between
  // the calling thread and the ack listener; each holds mu while it reads or
  // writes it, and while it plays a tick.
  mutable std::mutex mu;

  const SilRun* run{nullptr};
  std::uint32_t run_id{0};
  sim::PlaybackCursor cursor;
  dds::WirePacker packer;  // the run's messages per input, so far
  std::size_t exposure_truths{0};  // of run->truth_theta written (each once: a rewind does not repeat them)
  bool ready{false};
  bool have_ack{false};
  std::uint32_t last_ack_seq{0};
  std::uint8_t last_ack_status{0};
  // The writer of the run's READY ack is the task's; acks of the run from any
  // other writer (a second calib-task, a rogue) are counted and ignored.
  dds_instance_handle_t task_writer{0};
  std::size_t foreign_acks{0};
  // A RESUMED ack from a new writer, held until the task's writer is gone.
  dds_instance_handle_t resume_writer{0};
  std::uint32_t resume_seq{0};
  std::size_t resumes{0};
  std::uint32_t estimate_readers{0};
  int recorders{0};  // readers of every sensor and tick writer besides calib-task's
  dds::LatencyTrace* trace{nullptr};
  std::uint32_t played{0};        // seq of the last tick whose writes were started
  std::size_t span_end{0};        // the listener plays tick j (0-based) on the OK ack of j-1 while j < span_end
  bool span_write_failed{false};  // a write of a tick the listener played failed
  std::uint32_t ack_stamped{0};   // listener mode: the last seq stamped kSimAckTaken

  void stamp(dds::TracePoint p, std::uint32_t seq) const {
    if (trace != nullptr) trace->stamp(p, run_id, seq);
  }

  int domain;
  std::string security_dir;
  std::string operator_exe;
  OperatorProcess operator_process;  // secure runs only

  Impl(int domain_id, const std::string& security, const std::string& op_exe)
      : domain(domain_id), security_dir(security), operator_exe(op_exe) {
    const dds::SecurityIdentity id{security_dir.c_str(), dds::SecurityRole::kSim};
    const dds_return_t rc = node.create(static_cast<dds_domainid_t>(domain), id);
    if (!node.participant().ok()) {
      throw std::runtime_error("cannot create a participant on domain " + std::to_string(domain) + ": " +
                               dds_strretcode(rc));
    }
    check(rc, "DDS entity creation failed");
    const dds::Participant& p = node.participant();
    check(dds::create_ports(p, w_tick, w_truth, w_exposure_truth, r_ack, r_health), "DDS entity creation failed");
    if (!secure()) check(dds::create_ports(p, w_cfg, w_cat), "DDS entity creation failed");
    // The sensor writers batch: a tick's samples of one writer leave in one
    // packet when publish_samples flushes it (docs/performance.md "DDS path
    // breakdown"). Cyclone 0.10 has no per-writer batching QoS: a writer takes
    // the domain's WriteBatch setting when it is created, and
    // dds_write_set_batch changes that setting (and, in 0.10, no existing
    // writer: its push-down skips the publishers), so it is on only while these
    // writers are created.
    dds_write_set_batch(true);
    const dds_return_t out_rc = std::apply([&](auto&... out) { return dds::create_ports(p, out.port...); }, outputs);
    dds_write_set_batch(false);
    check(out_rc, "DDS entity creation failed");
    check(node.attach({&r_ack.data, &r_health.data}), "waitset attach failed");
    ack_ws = dds::WaitSet(p);
    check(ack_ws.ok() ? ack_ws.attach(r_ack.data, 0) : ack_ws.error(), "waitset attach failed");
    check(ack_ws.attach(node.guard(), 1), "waitset attach failed");
    wake = dds::GuardCondition(p);
    listener_ws = dds::WaitSet(p);
    check(wake.ok() ? listener_ws.attach(wake, 0) : wake.error(), "waitset attach failed");
    check(listener_ws.ok() ? listener_ws.attach(node.guard(), 1) : listener_ws.error(), "waitset attach failed");
    // wait_ready's and wait_matched's waitset: the listener's READY hand-back wakes them too.
    check(node.waitset().attach(wake, 3), "waitset attach failed");
  }
  // The listener must not run into a half-destroyed player: Cyclone's
  // dds_set_listener waits for a call in progress to return.
  ~Impl() {
    if (listener_on) (void)dds_set_listener(r_ack.reader.get(), nullptr);
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  [[nodiscard]] bool secure() const { return !security_dir.empty(); }

  // Config and catalogue: ours to write in a plain run, the operator's in a secure one.
  void publish_setup(const calib_msg_CalibrationConfig& cfg, const calib_msg_MarkerCatalogue& cat) {
    if (secure()) {
      if (operator_exe.empty()) throw std::runtime_error("secure run without an operator executable");
      operator_process.start(operator_exe, domain, security_dir, cfg, cat);
    } else if (w_cat.write(cat) != DDS_RETCODE_OK || w_cfg.write(cfg) != DDS_RETCODE_OK) {
      throw std::runtime_error("cannot publish the run set-up");
    }
  }

  template <class Sample>
  Output<Sample>& output() {
    return std::get<Output<Sample>>(outputs);
  }

  void take_replies() {
    take_acks();
    take_health();
  }

  void take_acks() {
    (void)r_ack.drain([&](const calib_msg_TickAck& a, const dds_sample_info_t& info) {
      if (a.run_id != run_id) return;
      if (task_writer == 0 && a.seq == 0 && a.status == calib_msg_ACK_READY) task_writer = info.publication_handle;
      if (info.publication_handle != task_writer && a.status == calib_msg_ACK_RESUMED && task_writer != 0) {
        resume_writer = info.publication_handle;
        resume_seq = a.seq;
        return;
      }
      if (info.publication_handle != task_writer) {
        ++foreign_acks;
        return;
      }
      if (a.seq == 0 && a.status == calib_msg_ACK_READY) ready = true;
      if (a.seq > 0 && (!have_ack || a.seq > last_ack_seq)) {
        last_ack_seq = a.seq;
        last_ack_status = a.status;
        have_ack = true;
      }
    });
  }

  // The health reader exists from start_run until the run is ready: the sim
  // reads the task's health only to know its estimate's readers
  // (wait_ready). During the play the task's health writer then has no
  // reader in this process, so none of its per-tick samples is sent here, and
  // this process's receive thread never wakes for one (docs/performance.md
  // "The next tick from the ack listener").
  void open_health() {
    if (r_health.reader.ok()) return;
    r_health.reader = dds::Reader<calib_msg_TaskHealth>(node.participant(), r_health.topic);
    r_health.data = dds::ReadCondition(r_health.reader);
    check(dds::first_error({&r_health.reader, &r_health.data}), "DDS entity creation failed");
    check(node.waitset().attach(r_health.data, 1), "waitset attach failed");
  }
  void close_health() {
    r_health.data.reset();  // deleting a condition detaches it from the waitset
    r_health.reader.reset();
  }

  // The calling thread's only (the listener leaves the health to it).
  void take_health() {
    if (!r_health.reader.ok()) return;
    (void)r_health.drain([&](const calib_msg_TaskHealth& h) {
      if (h.run_id == run_id) estimate_readers = h.estimate_readers;
    });
  }

  // Adopts a held RESUMED ack once the task's writer is no longer matched and
  // the resumed tick is one the sim has published; true when adopted.
  bool adopt_resume(std::uint32_t awaited_seq) {
    if (resume_writer == 0 || dds::is_matched_publication(r_ack.reader.get(), task_writer)) return false;
    const dds_instance_handle_t writer = resume_writer;
    resume_writer = 0;
    if (resume_seq >= awaited_seq + 1) {  // a tick not yet published: not a resume of this run
      ++foreign_acks;
      return false;
    }
    task_writer = writer;
    ++resumes;
    last_ack_seq = resume_seq;
    have_ack = resume_seq > 0;
    return true;
  }

  bool publish_samples(std::size_t k) {
    if (run == nullptr || k >= run->ticks.size()) return false;
    played = static_cast<std::uint32_t>(k + 1);
    stamp(dds::TracePoint::kSimSamplesBegin, played);
    // An image's centroids are one CentroidBatch (one write instead of 16),
    // and the sensor writers batch (constructor): each writer's samples of
    // the tick go out in one packet at its flush, before the SimTick is
    // written, so one wake-up of the task's receive thread per writer.
    bool wrote[kInputCount]{};
    bool ok = true;
    packer.tick([&](auto&& sink) { sim::deliver_until(run->v, run->ticks[k], cursor, sink); },
                [&]<class S>(std::type_identity<S>, const dds::MsgOf<S>& m) {
                  ok = ok && output<S>().port.write(m) == DDS_RETCODE_OK;
                  wrote[kInputIndex<S>] = true;
                });
    for_each_input([&]<class S>(std::type_identity<S>) {
      if (wrote[kInputIndex<S>]) dds_write_flush(output<S>().port.writer.get());
    });
    ok = publish_exposure_truths(k) && ok;
    stamp(dds::TracePoint::kSimSamplesEnd, static_cast<std::uint32_t>(k + 1));
    return ok;
  }

  // A moving truth: theta at each exposure the tick reaches (at the last
  // tick, every one left), each once.
  bool publish_exposure_truths(std::size_t k) {
    const std::vector<sim::ExposureTheta>& truth = run->truth_theta;
    const bool last = k + 1 == run->ticks.size();
    bool ok = true;
    while (exposure_truths < truth.size() && (last || truth[exposure_truths].t_s <= run->ticks[k])) {
      const sim::ExposureTheta& e = truth[exposure_truths++];
      calib_msg_ExposureTruth m{};
      m.run_id = run_id;
      m.seq = static_cast<std::uint32_t>(exposure_truths);
      m.image_id = e.image_id;
      m.t = e.t_s;
      dds::vec3_to(e.theta, m.theta_true);
      ok = ok && w_exposure_truth.write(m) == DDS_RETCODE_OK;
    }
    return ok;
  }

  // A moving run's readers of the exposure truths: every monitor and recorder waited for.
  [[nodiscard]] bool exposure_truth_matched(int monitors) const {
    return run == nullptr || run->truth_theta.empty() ||
           w_exposure_truth.writer.matched() >= std::max(monitors, 0) + recorders;
  }

  bool publish_tick(std::size_t k) {
    if (run == nullptr || k >= run->ticks.size()) return false;
    calib_msg_SimTick t{};
    t.run_id = run_id;
    t.seq = static_cast<std::uint32_t>(k + 1);
    t.t = run->ticks[k];
    packer.announce(t);
    t.last = k + 1 == run->ticks.size();
    const bool ok = w_tick.write(t) == DDS_RETCODE_OK;
    stamp(dds::TracePoint::kSimTickWritten, t.seq);
    return ok;
  }

  // Ack-listener mode (holding mu): the ack of the last tick played, stamped
  // once, where it was taken (by the listener; wait_ready's takes are before a run's first tick).
  void note_played_ack() {
    if (have_ack && last_ack_seq >= played && played > ack_stamped) {
      ack_stamped = played;
      stamp(dds::TracePoint::kSimAckTaken, played);
    }
  }

  // The listener plays on: the latest ack is the OK one of the last tick
  // played, from the task's writer, with no RESUMED ack held, the next tick is
  // in the span and no signal stopped the run.
  [[nodiscard]] bool may_play_on() const {
    return have_ack && last_ack_seq == played && last_ack_status == calib_msg_ACK_OK && resume_writer == 0 &&
           played < span_end && run != nullptr && played < run->ticks.size() && !node.guard().triggered();
  }

  static void on_ack_data(dds_entity_t /*reader*/, void* impl) { static_cast<Impl*>(impl)->ack_listener_body(); }

  // Cyclone's receive thread, on every ack delivered: take it, and play the
  // next tick at once or hand back to the calling thread.
  void ack_listener_body() {
    bool hand_back = true;
    {
      const std::lock_guard<std::mutex> lock(mu);
      if (trace != nullptr) trace->stamp(dds::TracePoint::kSimAckDelivered, 0, 0);
      take_acks();
      note_played_ack();
      if (may_play_on()) {
        const std::size_t k = played;
        span_write_failed = !publish_samples(k) || !publish_tick(k);
        hand_back = span_write_failed;
      }
    }
    if (hand_back) (void)wake.set(true);
  }

  // Ack-listener mode: the waits of the calling thread. Until the ack of
  // `seq` (follow: of the last tick played, as the listener plays on) is in;
  // the timeout counts from the last tick played. The span ends on return.
  Wait wait_listener(std::uint32_t seq, bool follow, double timeout_s, const dds::SignalWatcher* signals) {
    double deadline = dds::wall_now() + timeout_s;
    std::uint32_t seen = 0;
    for (;;) {
      (void)wake.set(false);  // before looking: a hand-back after the look sets it again
      {
        // The listener alone takes the acks here: a take by this thread could
        // take an OK ack before the listener and end the span early.
        const std::lock_guard<std::mutex> lock(mu);
        note_played_ack();
        const std::uint32_t target = follow ? played : seq;
        const std::optional<Wait> done = span_outcome(target, follow);
        if (done) {
          span_end = 0;
          return *done;
        }
        if (target != seen) {
          seen = target;
          deadline = dds::wall_now() + timeout_s;
        }
      }
      take_health();
      const bool interrupt = interrupted(signals);
      if (interrupt || dds::wall_now() > deadline) {
        const std::lock_guard<std::mutex> lock(mu);
        span_end = 0;
        return interrupt ? Wait::kInterrupted : Wait::kTimeout;
      }
      (void)listener_ws.wait(DDS_MSECS(100));
    }
  }

  std::optional<Wait> span_outcome(std::uint32_t target, bool follow) {
    if (follow && span_write_failed) return Wait::kWriteFailed;
    if (have_ack && last_ack_seq >= target) return Wait::kOk;
    if (adopt_resume(target)) return Wait::kResumed;
    return std::nullopt;
  }

  bool writers_matched() const {
    return w_tick.writer.matched() > recorders && all_inputs([&]<class S>(std::type_identity<S>) {
      return std::get<Output<S>>(outputs).port.writer.matched() > recorders;
    });
  }

  bool interrupted(const dds::SignalWatcher* s) const {
    if (s != nullptr && s->requested()) return true;
    return node.guard().triggered();
  }
};

LockStepPlayer::LockStepPlayer(int domain, const std::string& security_dir, const std::string& operator_exe)
    : d_(std::make_unique<Impl>(domain, security_dir, operator_exe)) {}
LockStepPlayer::~LockStepPlayer() = default;

const dds::Participant& LockStepPlayer::participant() const { return d_->node.participant(); }
dds_entity_t LockStepPlayer::guard() const { return d_->node.guard().get(); }
std::uint32_t LockStepPlayer::run_id() const { return d_->run_id; }
std::size_t LockStepPlayer::tick_count() const { return d_->run != nullptr ? d_->run->ticks.size() : 0; }
std::uint8_t LockStepPlayer::last_ack_status() const {
  const std::lock_guard<std::mutex> lock(d_->mu);
  return d_->last_ack_status;
}
std::uint32_t LockStepPlayer::last_ack_seq() const {
  const std::lock_guard<std::mutex> lock(d_->mu);
  return d_->have_ack ? d_->last_ack_seq : 0;
}
std::uint32_t LockStepPlayer::played() const {
  const std::lock_guard<std::mutex> lock(d_->mu);
  return d_->played;
}
std::size_t LockStepPlayer::foreign_acks() const {
  const std::lock_guard<std::mutex> lock(d_->mu);
  return d_->foreign_acks + (d_->resume_writer != 0 ? 1 : 0);
}
std::size_t LockStepPlayer::resume_tick() const {
  const std::lock_guard<std::mutex> lock(d_->mu);
  return d_->resume_seq;
}
std::size_t LockStepPlayer::resumes() const {
  const std::lock_guard<std::mutex> lock(d_->mu);
  return d_->resumes;
}
bool LockStepPlayer::ack_listener() const { return d_->listener_on; }

void LockStepPlayer::rewind(std::size_t k) {
  Impl& d = *d_;
  const std::lock_guard<std::mutex> lock(d.mu);
  d.cursor = sim::PlaybackCursor{};
  d.packer.start(d.run_id);
  if (d.run == nullptr) return;
  for (std::size_t j = 0; j < k && j < d.run->ticks.size(); ++j) {
    d.packer.tick([&](auto&& sink) { sim::deliver_until(d.run->v, d.run->ticks[j], d.cursor, sink); },
                  [](auto, const auto&) {});
  }
}

LockStepPlayer::Wait LockStepPlayer::wait_matched(double timeout_s, const dds::SignalWatcher* signals) {
  Impl& d = *d_;
  const double deadline = dds::wall_now() + timeout_s;
  while (!d.writers_matched()) {
    (void)d.wake.set(false);  // a hand-back of the ack listener would keep the waitset triggered
    if (d.interrupted(signals)) return Wait::kInterrupted;
    if (dds::wall_now() > deadline) return Wait::kTimeout;
    (void)d.node.waitset().wait(DDS_MSECS(50));
  }
  return Wait::kOk;
}

std::uint32_t LockStepPlayer::start_run(const SilRun& run) {
  Impl& d = *d_;
  const std::lock_guard<std::mutex> lock(d.mu);
  d.run = &run;
  d.run_id = draw_run_id();
  d.cursor = sim::PlaybackCursor{};
  d.packer.start(d.run_id);
  d.exposure_truths = 0;
  d.ready = false;
  d.have_ack = false;
  d.last_ack_seq = 0;
  d.task_writer = 0;
  d.foreign_acks = 0;
  d.resume_writer = 0;
  d.resume_seq = 0;
  d.resumes = 0;
  d.estimate_readers = 0;
  d.played = 0;
  d.span_end = 0;
  d.span_write_failed = false;
  d.ack_stamped = 0;

  auto cfg = std::make_unique<calib_msg_CalibrationConfig>();
  dds::to_msg(run.setup, d.run_id, run.cfg.name.c_str(), *cfg);
  auto cat = std::make_unique<calib_msg_MarkerCatalogue>();
  if (dds::to_msg(run.v.catalogue.data(), static_cast<int>(run.v.catalogue.size()), d.run_id, *cat) != Status::kOk) {
    throw std::runtime_error("catalogue too large for the topic");
  }
  calib_msg_Truth truth{};
  truth.run_id = d.run_id;
  truth.seed = run.seed;
  truth.variant = run.v.k;
  truth.n_trackers = static_cast<std::uint32_t>(run.v.n_trackers);
  dds::vec3_to(run.v.truth.theta, truth.theta_true);
  dds::mat3_to(run.v.truth.C_EK, truth.C_EK_true);
  dds::mat3_to(run.v.C_EK_model, truth.C_EK_model);
  truth.focal_length_true = run.v.truth.focal_length_m;
  truth.focal_length_model = run.v.truth.focal_length_model_m;
  truth.ticks = static_cast<std::uint32_t>(run.ticks.size());
  truth.exposure_truths = static_cast<std::uint32_t>(run.truth_theta.size());
  std::snprintf(truth.scenario, sizeof truth.scenario, "%s", run.cfg.name.c_str());
  std::snprintf(truth.scenario_sha256, sizeof truth.scenario_sha256, "%s", run.cfg.source.sha256.c_str());
  if (run.has_truth && d.w_truth.write(truth) != DDS_RETCODE_OK) {
    throw std::runtime_error("cannot publish the run set-up");
  }
  d.open_health();
  d.publish_setup(*cfg, *cat);
  return d.run_id;
}

LockStepPlayer::Wait LockStepPlayer::wait_ready(double timeout_s, int monitors, const dds::SignalWatcher* signals) {
  Impl& d = *d_;
  const double deadline = dds::wall_now() + timeout_s;
  for (;;) {
    (void)d.wake.set(false);  // before looking: a hand-back of the ack listener after the look sets it again
    bool ready = false;
    {
      const std::lock_guard<std::mutex> lock(d.mu);
      d.take_acks();
      ready = d.ready;
    }
    d.take_health();
    const bool monitors_ok = monitors <= 0 || d.estimate_readers >= static_cast<std::uint32_t>(monitors);
    if (ready && d.writers_matched() && monitors_ok && d.exposure_truth_matched(monitors)) {
      d.close_health();
      return Wait::kOk;
    }
    if (d.interrupted(signals)) return Wait::kInterrupted;
    if (d.secure() && d.operator_process.failed()) return Wait::kSetupFailed;
    if (dds::wall_now() > deadline) return Wait::kTimeout;
    (void)d.node.waitset().wait(DDS_MSECS(50));
  }
}

std::string LockStepPlayer::readiness() const {
  const Impl& d = *d_;
  bool ready = false;
  {
    const std::lock_guard<std::mutex> lock(d.mu);
    ready = d.ready;
  }
  return std::string("ready ack: ") + (ready ? "yes" : "no") + ", writers matched: " +
         (d.writers_matched() ? "yes" : "no") + " (readers wanted per writer: " + std::to_string(1 + d.recorders) +
         ", the task's and " + std::to_string(d.recorders) + " recorder(s)), monitors seen by the task: " +
         std::to_string(d.estimate_readers) +
         (d.run == nullptr || d.run->truth_theta.empty()
              ? ""
              : ", readers of calib_exposure_truth: " + std::to_string(d.w_exposure_truth.writer.matched()) +
                    " (wanted: the monitors and the recorders)");
}

void LockStepPlayer::set_wait_recorders(int recorders) { d_->recorders = recorders; }

bool LockStepPlayer::publish_samples(std::size_t k) {
  const std::lock_guard<std::mutex> lock(d_->mu);
  return d_->publish_samples(k);
}

bool LockStepPlayer::publish_tick(std::size_t k) {
  const std::lock_guard<std::mutex> lock(d_->mu);
  return d_->publish_tick(k);
}

LockStepPlayer::Wait LockStepPlayer::wait_ack(std::uint32_t seq, double timeout_s, const dds::SignalWatcher* signals) {
  Impl& d = *d_;
  if (d.listener_on) return d.wait_listener(seq, false, timeout_s, signals);
  const double deadline = dds::wall_now() + timeout_s;
  for (;;) {
    d.take_replies();
    if (d.have_ack && d.last_ack_seq >= seq) {
      d.stamp(dds::TracePoint::kSimAckTaken, seq);
      return Wait::kOk;
    }
    if (d.adopt_resume(seq)) return Wait::kResumed;
    if (d.interrupted(signals)) return Wait::kInterrupted;
    if (dds::wall_now() > deadline) return Wait::kTimeout;
    (void)d.ack_ws.wait(DDS_MSECS(100));
    d.stamp(dds::TracePoint::kSimWake, seq);
  }
}

void LockStepPlayer::set_trace(dds::LatencyTrace* trace) {
  // In ack-listener mode the listener stamps the delivery itself.
  if (trace != nullptr && !d_->listener_on) {
    check(dds::install_delivery_stamp(d_->r_ack.reader.get(), trace, dds::TracePoint::kSimAckDelivered),
          "trace listener");
  }
  const std::lock_guard<std::mutex> lock(d_->mu);
  d_->trace = trace;
}

void LockStepPlayer::set_ack_listener(bool on) {
  Impl& d = *d_;
  if (on == d.listener_on) return;
  const dds_entity_t reader = d.r_ack.reader.get();
  if (!on) {
    d.listener_on = false;
    check(dds_set_listener(reader, nullptr), "ack listener");  // waits for a call in progress
    dds::LatencyTrace* const trace = d.trace;
    if (trace != nullptr) check(dds::install_delivery_stamp(reader, trace, dds::TracePoint::kSimAckDelivered), "trace listener");
    return;
  }
  dds_listener_t* l = dds_create_listener(&d);
  if (l == nullptr) throw std::runtime_error("ack listener: out of memory");
  dds_lset_data_available(l, &Impl::on_ack_data);
  const dds_return_t rc = dds_set_listener(reader, l);  // replaces a trace's delivery stamp
  dds_delete_listener(l);                               // the reader keeps its own copy
  check(rc, "ack listener");
  d.listener_on = true;
}

bool LockStepPlayer::play_on(std::size_t k, std::size_t end) {
  Impl& d = *d_;
  const std::lock_guard<std::mutex> lock(d.mu);
  if (d.run == nullptr || k >= d.run->ticks.size()) return false;
  d.span_end = d.listener_on ? std::min(end, d.run->ticks.size()) : 0;
  d.span_write_failed = false;
  return d.publish_samples(k) && d.publish_tick(k);
}

LockStepPlayer::Wait LockStepPlayer::wait_played(double timeout_s, const dds::SignalWatcher* signals) {
  Impl& d = *d_;
  if (d.listener_on) return d.wait_listener(0, true, timeout_s, signals);
  return wait_ack(played(), timeout_s, signals);
}

void LockStepPlayer::flush(dds_duration_t timeout) const {
  (void)d_->w_truth.writer.wait_for_acks(timeout);
  if (!d_->secure()) (void)d_->w_cfg.writer.wait_for_acks(timeout);
  (void)d_->w_tick.writer.wait_for_acks(timeout);
}

}  // namespace calib::sil
