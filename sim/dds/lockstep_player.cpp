#include "calib/sim/dds/lockstep_player.hpp"

#include <chrono>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <unistd.h>

#include "calib/dds/convert.hpp"
#include "calib/dds/protocol.hpp"

namespace calib::sil {

namespace {
double wall_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
std::uint32_t draw_run_id() {
  static std::mt19937 gen(std::random_device{}() ^ (static_cast<std::uint32_t>(getpid()) << 8));
  std::uint32_t id = 0;
  while (id == 0) id = static_cast<std::uint32_t>(gen());
  return id;
}
}  // namespace

struct LockStepPlayer::Impl {
  dds::Participant p;
  dds::Topic t_st, t_gps, t_cen, t_tick, t_ack, t_cfg, t_cat, t_truth, t_health;
  dds::Writer<calib_msg_StarTrackerAttitude> w_st;
  dds::Writer<calib_msg_GpsFix> w_gps;
  dds::Writer<calib_msg_MarkerCentroid> w_cen;
  dds::Writer<calib_msg_SimTick> w_tick;
  dds::Writer<calib_msg_CalibrationConfig> w_cfg;
  dds::Writer<calib_msg_MarkerCatalogue> w_cat;
  dds::Writer<calib_msg_Truth> w_truth;
  dds::Reader<calib_msg_TickAck> r_ack;
  dds::Reader<calib_msg_TaskHealth> r_health;
  dds::ReadCondition c_ack, c_health;
  dds::GuardCondition guard;
  dds::WaitSet ws;
  dds::TakeBuffer<calib_msg_TickAck, 16> acks;
  dds::TakeBuffer<calib_msg_TaskHealth, 8> health;

  const SilRun* run{nullptr};
  std::uint32_t run_id{0};
  sim::PlaybackCursor cursor;
  std::uint32_t n_st{0}, n_gps{0}, n_cen{0};
  bool ready{false};
  bool have_ack{false};
  std::uint32_t last_ack_seq{0};
  std::uint8_t last_ack_status{0};
  std::uint32_t estimate_readers{0};

  explicit Impl(int domain) : p(domain) {
    if (!p.ok()) {
      throw std::runtime_error("cannot create a participant on domain " + std::to_string(domain) + ": " +
                               dds_strretcode(p.error()));
    }
    t_st = dds::Topic::of<calib_msg_StarTrackerAttitude>(p);
    t_gps = dds::Topic::of<calib_msg_GpsFix>(p);
    t_cen = dds::Topic::of<calib_msg_MarkerCentroid>(p);
    t_tick = dds::Topic::of<calib_msg_SimTick>(p);
    t_ack = dds::Topic::of<calib_msg_TickAck>(p);
    t_cfg = dds::Topic::of<calib_msg_CalibrationConfig>(p);
    t_cat = dds::Topic::of<calib_msg_MarkerCatalogue>(p);
    t_truth = dds::Topic::of<calib_msg_Truth>(p);
    t_health = dds::Topic::of<calib_msg_TaskHealth>(p);
    w_st = dds::Writer<calib_msg_StarTrackerAttitude>(p, t_st);
    w_gps = dds::Writer<calib_msg_GpsFix>(p, t_gps);
    w_cen = dds::Writer<calib_msg_MarkerCentroid>(p, t_cen);
    w_tick = dds::Writer<calib_msg_SimTick>(p, t_tick);
    w_cfg = dds::Writer<calib_msg_CalibrationConfig>(p, t_cfg);
    w_cat = dds::Writer<calib_msg_MarkerCatalogue>(p, t_cat);
    w_truth = dds::Writer<calib_msg_Truth>(p, t_truth);
    r_ack = dds::Reader<calib_msg_TickAck>(p, t_ack);
    r_health = dds::Reader<calib_msg_TaskHealth>(p, t_health);
    c_ack = dds::ReadCondition(r_ack);
    c_health = dds::ReadCondition(r_health);
    guard = dds::GuardCondition(p);
    ws = dds::WaitSet(p);
    const dds::Entity* all[] = {&t_st, &t_gps, &t_cen, &t_tick, &t_ack, &t_cfg, &t_cat, &t_truth,
                                &t_health, &w_st, &w_gps, &w_cen, &w_tick, &w_cfg, &w_cat, &w_truth,
                                &r_ack, &r_health, &c_ack, &c_health, &guard, &ws};
    for (const dds::Entity* e : all) {
      if (!e->ok()) throw std::runtime_error(std::string("DDS entity creation failed: ") + dds_strretcode(e->error()));
    }
    if (ws.attach(c_ack, 0) != DDS_RETCODE_OK || ws.attach(c_health, 1) != DDS_RETCODE_OK ||
        ws.attach(guard, 2) != DDS_RETCODE_OK) {
      throw std::runtime_error("waitset attach failed");
    }
  }

  void take_replies() {
    for (;;) {
      const dds_return_t n = acks.take(r_ack);
      if (n <= 0) break;
      for (int i = 0; i < n; ++i) {
        if (!acks.valid(i) || acks[i].run_id != run_id) continue;
        const calib_msg_TickAck& a = acks[i];
        if (a.seq == 0 && a.status == calib_msg_ACK_READY) ready = true;
        if (a.seq > 0 && (!have_ack || a.seq > last_ack_seq)) {
          last_ack_seq = a.seq;
          last_ack_status = a.status;
          have_ack = true;
        }
      }
    }
    for (;;) {
      const dds_return_t n = health.take(r_health);
      if (n <= 0) break;
      for (int i = 0; i < n; ++i)
        if (health.valid(i) && health[i].run_id == run_id) estimate_readers = health[i].estimate_readers;
    }
  }

  bool writers_matched() const {
    return w_st.matched() > 0 && w_gps.matched() > 0 && w_cen.matched() > 0 && w_tick.matched() > 0;
  }

  bool interrupted(const dds::SignalWatcher* s) const {
    if (s != nullptr && s->requested()) return true;
    return guard.triggered();
  }
};

LockStepPlayer::LockStepPlayer(int domain) : d_(std::make_unique<Impl>(domain)) {}
LockStepPlayer::~LockStepPlayer() = default;

const dds::Participant& LockStepPlayer::participant() const { return d_->p; }
dds_entity_t LockStepPlayer::guard() const { return d_->guard.get(); }
std::uint32_t LockStepPlayer::run_id() const { return d_->run_id; }
std::size_t LockStepPlayer::tick_count() const { return d_->run != nullptr ? d_->run->ticks.size() : 0; }
std::uint8_t LockStepPlayer::last_ack_status() const { return d_->last_ack_status; }
std::uint32_t LockStepPlayer::n_star_tracker() const { return d_->n_st; }
std::uint32_t LockStepPlayer::n_gps() const { return d_->n_gps; }
std::uint32_t LockStepPlayer::n_centroids() const { return d_->n_cen; }

std::uint32_t LockStepPlayer::start_run(const SilRun& run) {
  Impl& d = *d_;
  d.run = &run;
  d.run_id = draw_run_id();
  d.cursor = sim::PlaybackCursor{};
  d.n_st = d.n_gps = d.n_cen = 0;
  d.ready = false;
  d.have_ack = false;
  d.last_ack_seq = 0;
  d.estimate_readers = 0;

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
  std::snprintf(truth.scenario, sizeof truth.scenario, "%s", run.cfg.name.c_str());
  if (d.w_truth.write(truth) != DDS_RETCODE_OK || d.w_cat.write(*cat) != DDS_RETCODE_OK ||
      d.w_cfg.write(*cfg) != DDS_RETCODE_OK) {
    throw std::runtime_error("cannot publish the run set-up");
  }
  return d.run_id;
}

LockStepPlayer::Wait LockStepPlayer::wait_ready(double timeout_s, int monitors, const dds::SignalWatcher* signals) {
  Impl& d = *d_;
  const double deadline = wall_now() + timeout_s;
  for (;;) {
    d.take_replies();
    const bool monitors_ok = monitors <= 0 || d.estimate_readers >= static_cast<std::uint32_t>(monitors);
    if (d.ready && d.writers_matched() && monitors_ok) return Wait::kOk;
    if (d.interrupted(signals)) return Wait::kInterrupted;
    if (wall_now() > deadline) return Wait::kTimeout;
    (void)d.ws.wait(DDS_MSECS(50));
  }
}

std::string LockStepPlayer::readiness() const {
  const Impl& d = *d_;
  return std::string("ready ack: ") + (d.ready ? "yes" : "no") + ", writers matched: " +
         (d.writers_matched() ? "yes" : "no") + ", monitors seen by the task: " + std::to_string(d.estimate_readers);
}

int LockStepPlayer::publish_samples(std::size_t k) {
  Impl& d = *d_;
  if (d.run == nullptr || k >= d.run->ticks.size()) return -1;
  struct Sink {
    Impl& d;
    bool ok{true};
    int centroids{0};
    void operator()(const StarTrackerSample& x) {
      calib_msg_StarTrackerAttitude m{};
      dds::to_msg(x, d.run_id, ++d.n_st, m);
      ok = ok && d.w_st.write(m) == DDS_RETCODE_OK;
    }
    void operator()(const GpsFix& x) {
      calib_msg_GpsFix m{};
      dds::to_msg(x, d.run_id, ++d.n_gps, m);
      ok = ok && d.w_gps.write(m) == DDS_RETCODE_OK;
    }
    void operator()(const MarkerCentroid& x) {
      calib_msg_MarkerCentroid m{};
      dds::to_msg(x, d.run_id, ++d.n_cen, m);
      ok = ok && d.w_cen.write(m) == DDS_RETCODE_OK;
      ++centroids;
    }
  } sink{d};
  sim::deliver_until(d.run->v, d.run->ticks[k], d.cursor, sink);
  return sink.ok ? sink.centroids : -1;
}

bool LockStepPlayer::publish_tick(std::size_t k) {
  Impl& d = *d_;
  if (d.run == nullptr || k >= d.run->ticks.size()) return false;
  calib_msg_SimTick t{};
  t.run_id = d.run_id;
  t.seq = static_cast<std::uint32_t>(k + 1);
  t.t = d.run->ticks[k];
  t.n_star_tracker = d.n_st;
  t.n_gps = d.n_gps;
  t.n_centroid = d.n_cen;
  t.last = k + 1 == d.run->ticks.size();
  return d.w_tick.write(t) == DDS_RETCODE_OK;
}

LockStepPlayer::Wait LockStepPlayer::wait_ack(std::uint32_t seq, double timeout_s, const dds::SignalWatcher* signals) {
  Impl& d = *d_;
  const double deadline = wall_now() + timeout_s;
  for (;;) {
    d.take_replies();
    if (d.have_ack && d.last_ack_seq >= seq) return Wait::kOk;
    if (d.interrupted(signals)) return Wait::kInterrupted;
    if (wall_now() > deadline) return Wait::kTimeout;
    (void)d.ws.wait(DDS_MSECS(100));
  }
}

void LockStepPlayer::flush(dds_duration_t timeout) const {
  (void)d_->w_truth.wait_for_acks(timeout);
  (void)d_->w_cfg.wait_for_acks(timeout);
  (void)d_->w_tick.wait_for_acks(timeout);
}

}  // namespace calib::sil
