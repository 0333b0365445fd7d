// calib-sim: plays one variant of a scenario over DDS to calib-task, in
// lock-step (docs/dds.md): the samples of tick k, then SimTick k with the
// cumulative sample counts, then wait for TickAck k before tick k+1.
//
// Exit codes: 0 done (every tick acknowledged OK), 1 setup error, 2 bad
// arguments, 3 task not discovered in time, 4 ack timeout, 5 done but some
// ticks were not acknowledged OK, 130 interrupted.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <unistd.h>

#include "core/rotations.hpp"
#include "dds/convert.hpp"
#include "dds/entities.hpp"
#include "dds/environment.hpp"
#include "dds/protocol.hpp"
#include "dds/signals.hpp"
#include "sil_run.hpp"
#include "sim/playback.hpp"

using namespace calib;

namespace {

struct Options {
  sil::SilOptions sil;
  std::uint64_t seed{0};
  bool have_seed{false};
  int n_st{0};
  int domain{0};
  double realtime_factor{0.0};
  double ack_timeout_s{10.0};
  double discovery_timeout_s{30.0};
  int wait_monitors{0};
  double linger_s{0.0};
  int progress_every{200};
  bool quiet{false};
};

double wall_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::uint32_t draw_run_id() {
  std::random_device rd;
  std::uint32_t id = 0;
  while (id == 0) id = static_cast<std::uint32_t>(rd()) ^ (static_cast<std::uint32_t>(getpid()) << 16);
  return id;
}

class Sim {
 public:
  Sim(const Options& o, sil::SilRun run) : opt_(o), run_(std::move(run)) {}

  int main() {
    run_id_ = draw_run_id();
    if (!create()) return 1;
    signals_.start(guard_.get());
    const int rc = play();
    signals_.stop();
    return rc;
  }

 private:
  bool create() {
    p_ = dds::Participant(opt_.domain);
    if (!p_.ok()) {
      std::fprintf(stderr, "calib-sim: cannot create a participant on domain %d: %s\n", opt_.domain,
                   dds_strretcode(p_.error()));
      return false;
    }
    t_st_ = dds::Topic::of<calib_msg_StarTrackerAttitude>(p_);
    t_gps_ = dds::Topic::of<calib_msg_GpsFix>(p_);
    t_cen_ = dds::Topic::of<calib_msg_MarkerCentroid>(p_);
    t_tick_ = dds::Topic::of<calib_msg_SimTick>(p_);
    t_ack_ = dds::Topic::of<calib_msg_TickAck>(p_);
    t_cfg_ = dds::Topic::of<calib_msg_CalibrationConfig>(p_);
    t_cat_ = dds::Topic::of<calib_msg_MarkerCatalogue>(p_);
    t_truth_ = dds::Topic::of<calib_msg_Truth>(p_);
    t_health_ = dds::Topic::of<calib_msg_TaskHealth>(p_);
    w_st_ = dds::Writer<calib_msg_StarTrackerAttitude>(p_, t_st_);
    w_gps_ = dds::Writer<calib_msg_GpsFix>(p_, t_gps_);
    w_cen_ = dds::Writer<calib_msg_MarkerCentroid>(p_, t_cen_);
    w_tick_ = dds::Writer<calib_msg_SimTick>(p_, t_tick_);
    w_cfg_ = dds::Writer<calib_msg_CalibrationConfig>(p_, t_cfg_);
    w_cat_ = dds::Writer<calib_msg_MarkerCatalogue>(p_, t_cat_);
    w_truth_ = dds::Writer<calib_msg_Truth>(p_, t_truth_);
    r_ack_ = dds::Reader<calib_msg_TickAck>(p_, t_ack_);
    r_health_ = dds::Reader<calib_msg_TaskHealth>(p_, t_health_);
    c_ack_ = dds::ReadCondition(r_ack_);
    c_health_ = dds::ReadCondition(r_health_);
    guard_ = dds::GuardCondition(p_);
    ws_ = dds::WaitSet(p_);
    const dds::Entity* all[] = {&t_st_, &t_gps_, &t_cen_, &t_tick_, &t_ack_, &t_cfg_, &t_cat_, &t_truth_,
                                &t_health_, &w_st_, &w_gps_, &w_cen_, &w_tick_, &w_cfg_, &w_cat_, &w_truth_,
                                &r_ack_, &r_health_, &c_ack_, &c_health_, &guard_, &ws_};
    for (const dds::Entity* e : all) {
      if (!e->ok()) {
        std::fprintf(stderr, "calib-sim: DDS entity creation failed: %s\n", dds_strretcode(e->error()));
        return false;
      }
    }
    if (ws_.attach(c_ack_, 0) != DDS_RETCODE_OK || ws_.attach(c_health_, 1) != DDS_RETCODE_OK ||
        ws_.attach(guard_, 2) != DDS_RETCODE_OK) {
      std::fputs("calib-sim: waitset attach failed\n", stderr);
      return false;
    }
    return true;
  }

  void log(const std::string& s) const {
    if (opt_.quiet) return;
    std::printf("calib-sim: %s\n", s.c_str());
    std::fflush(stdout);
  }

  bool publish_setup() {
    auto cfg = std::make_unique<calib_msg_CalibrationConfig>();
    dds::to_msg(run_.setup, run_id_, run_.cfg.name.c_str(), *cfg);
    auto cat = std::make_unique<calib_msg_MarkerCatalogue>();
    if (dds::to_msg(run_.v.catalogue.data(), static_cast<int>(run_.v.catalogue.size()), run_id_, *cat) != Status::kOk) {
      std::fputs("calib-sim: catalogue too large for the topic\n", stderr);
      return false;
    }
    calib_msg_Truth truth{};
    truth.run_id = run_id_;
    truth.seed = run_.seed;
    truth.variant = run_.v.k;
    truth.n_trackers = static_cast<std::uint32_t>(run_.v.n_trackers);
    dds::vec3_to(run_.v.truth.theta, truth.theta_true);
    dds::mat3_to(run_.v.truth.C_EK, truth.C_EK_true);
    dds::mat3_to(run_.v.C_EK_model, truth.C_EK_model);
    truth.focal_length_true = run_.v.truth.focal_length_m;
    truth.focal_length_model = run_.v.truth.focal_length_model_m;
    truth.ticks = static_cast<std::uint32_t>(run_.ticks.size());
    std::snprintf(truth.scenario, sizeof truth.scenario, "%s", run_.cfg.name.c_str());
    return w_cfg_.write(*cfg) == DDS_RETCODE_OK && w_cat_.write(*cat) == DDS_RETCODE_OK &&
           w_truth_.write(truth) == DDS_RETCODE_OK;
  }

  // Takes the task's acks (for this run) and health (for the monitor count).
  void take_replies() {
    for (;;) {
      const dds_return_t n = acks_.take(r_ack_);
      if (n <= 0) break;
      for (int i = 0; i < n; ++i) {
        if (!acks_.valid(i) || acks_[i].run_id != run_id_) continue;
        const calib_msg_TickAck& a = acks_[i];
        if (a.seq == 0 && a.status == calib_msg_ACK_READY) ready_ = true;
        if (a.seq > 0 && (a.seq > last_ack_seq_ || !have_ack_)) {
          last_ack_seq_ = a.seq;
          last_ack_status_ = a.status;
          have_ack_ = true;
        }
      }
    }
    for (;;) {
      const dds_return_t n = health_.take(r_health_);
      if (n <= 0) break;
      for (int i = 0; i < n; ++i) {
        if (!health_.valid(i) || health_[i].run_id != run_id_) continue;
        estimate_readers_ = health_[i].estimate_readers;
      }
    }
  }

  bool writers_matched() const {
    return w_st_.matched() > 0 && w_gps_.matched() > 0 && w_cen_.matched() > 0 && w_tick_.matched() > 0;
  }

  int wait_for_task() {
    const double deadline = wall_now() + opt_.discovery_timeout_s;
    while (wall_now() < deadline) {
      (void)ws_.wait(DDS_MSECS(100));
      if (signals_.requested()) return 130;
      take_replies();
      const bool monitors_ok = opt_.wait_monitors <= 0 || estimate_readers_ >= static_cast<std::uint32_t>(opt_.wait_monitors);
      if (ready_ && writers_matched() && monitors_ok) return 0;
    }
    std::fprintf(stderr,
                 "calib-sim: calib-task not ready within %.1f s (ready ack: %s, writers matched: %s, monitors: %u of %d)\n",
                 opt_.discovery_timeout_s, ready_ ? "yes" : "no", writers_matched() ? "yes" : "no", estimate_readers_,
                 opt_.wait_monitors);
    return 3;
  }

  int play() {
    if (!publish_setup()) {
      std::fputs("calib-sim: cannot publish the run set-up\n", stderr);
      return 1;
    }
    char buf[256];
    std::snprintf(buf, sizeof buf, "run 0x%08x: scenario '%s', seed %llu, variant %llu, %d tracker(s), %zu ticks, "
                  "%zu star-tracker / %zu GPS / %zu centroid samples, %zu catalogue entries",
                  run_id_, run_.cfg.name.c_str(), static_cast<unsigned long long>(run_.seed),
                  static_cast<unsigned long long>(run_.v.k), run_.v.n_trackers, run_.ticks.size(),
                  run_.v.star_tracker.size(), run_.v.gps.size(), run_.v.centroids.size(), run_.v.catalogue.size());
    log(buf);
    const int w = wait_for_task();
    if (w != 0) return w;
    log("calib-task ready; playing");

    sim::PlaybackCursor cursor;
    std::uint32_t n_st = 0, n_gps = 0, n_cen = 0;
    struct Sink {
      Sim& s;
      std::uint32_t& n_st;
      std::uint32_t& n_gps;
      std::uint32_t& n_cen;
      bool ok{true};
      void operator()(const StarTrackerSample& x) {
        calib_msg_StarTrackerAttitude m{};
        dds::to_msg(x, s.run_id_, ++n_st, m);
        ok = ok && s.w_st_.write(m) == DDS_RETCODE_OK;
      }
      void operator()(const GpsFix& x) {
        calib_msg_GpsFix m{};
        dds::to_msg(x, s.run_id_, ++n_gps, m);
        ok = ok && s.w_gps_.write(m) == DDS_RETCODE_OK;
      }
      void operator()(const MarkerCentroid& x) {
        calib_msg_MarkerCentroid m{};
        dds::to_msg(x, s.run_id_, ++n_cen, m);
        ok = ok && s.w_cen_.write(m) == DDS_RETCODE_OK;
      }
    } sink{*this, n_st, n_gps, n_cen};

    const double t0 = wall_now();
    double next_wall = t0;
    std::size_t not_ok = 0;
    for (std::size_t k = 0; k < run_.ticks.size(); ++k) {
      const double tick = run_.ticks[k];
      if (opt_.realtime_factor > 0.0 && k > 0) {
        // Gaps between passes are capped at 2 s of sim time.
        next_wall += std::min(tick - run_.ticks[k - 1], 2.0) / opt_.realtime_factor;
        const double sleep = next_wall - wall_now();
        if (sleep > 0) std::this_thread::sleep_for(std::chrono::duration<double>(sleep));
      }
      if (signals_.requested()) return 130;
      sim::deliver_until(run_.v, tick, cursor, sink);
      calib_msg_SimTick t{};
      t.run_id = run_id_;
      t.seq = static_cast<std::uint32_t>(k + 1);
      t.t = tick;
      t.n_star_tracker = n_st;
      t.n_gps = n_gps;
      t.n_centroid = n_cen;
      t.last = k + 1 == run_.ticks.size();
      if (!sink.ok || w_tick_.write(t) != DDS_RETCODE_OK) {
        std::fprintf(stderr, "calib-sim: write failed at tick %u\n", t.seq);
        return 1;
      }
      // Lock-step: the next tick only after this one is acknowledged.
      const double deadline = wall_now() + opt_.ack_timeout_s;
      while (!(have_ack_ && last_ack_seq_ >= t.seq)) {
        if (wall_now() > deadline) {
          std::fprintf(stderr, "calib-sim: no ack for tick %u (t = %.3f s) within %.1f s\n", t.seq, tick,
                       opt_.ack_timeout_s);
          return 4;
        }
        (void)ws_.wait(DDS_MSECS(100));
        if (signals_.requested()) return 130;
        take_replies();
      }
      if (last_ack_status_ != calib_msg_ACK_OK) {
        ++not_ok;
        std::fprintf(stderr, "calib-sim: tick %u acknowledged '%s'\n", t.seq,
                     dds::to_string(static_cast<dds::AckStatus>(last_ack_status_)));
      }
      if (opt_.progress_every > 0 && (t.seq % static_cast<std::uint32_t>(opt_.progress_every) == 0 || t.last)) {
        std::snprintf(buf, sizeof buf, "tick %u/%zu t = %.2f s", t.seq, run_.ticks.size(), tick);
        log(buf);
      }
    }
    const double wall = wall_now() - t0;
    std::snprintf(buf, sizeof buf, "done: %zu ticks in %.3f s wall (%.1f us per tick), %zu not OK", run_.ticks.size(),
                  wall, 1e6 * wall / static_cast<double>(std::max<std::size_t>(1, run_.ticks.size())), not_ok);
    log(buf);
    if (opt_.linger_s > 0.0) {
      log("lingering " + std::to_string(opt_.linger_s) + " s (truth and config stay available)");
      const double end = wall_now() + opt_.linger_s;
      while (wall_now() < end && !signals_.requested()) (void)ws_.wait(DDS_MSECS(100));
    }
    (void)w_truth_.wait_for_acks(DDS_SECS(1));
    return not_ok == 0 ? 0 : 5;
  }

  Options opt_;
  sil::SilRun run_;
  std::uint32_t run_id_{0};
  dds::SignalWatcher signals_;
  dds::Participant p_;
  dds::Topic t_st_, t_gps_, t_cen_, t_tick_, t_ack_, t_cfg_, t_cat_, t_truth_, t_health_;
  dds::Writer<calib_msg_StarTrackerAttitude> w_st_;
  dds::Writer<calib_msg_GpsFix> w_gps_;
  dds::Writer<calib_msg_MarkerCentroid> w_cen_;
  dds::Writer<calib_msg_SimTick> w_tick_;
  dds::Writer<calib_msg_CalibrationConfig> w_cfg_;
  dds::Writer<calib_msg_MarkerCatalogue> w_cat_;
  dds::Writer<calib_msg_Truth> w_truth_;
  dds::Reader<calib_msg_TickAck> r_ack_;
  dds::Reader<calib_msg_TaskHealth> r_health_;
  dds::ReadCondition c_ack_, c_health_;
  dds::GuardCondition guard_;
  dds::WaitSet ws_;
  dds::TakeBuffer<calib_msg_TickAck, 16> acks_;
  dds::TakeBuffer<calib_msg_TaskHealth, 8> health_;
  bool ready_{false};
  bool have_ack_{false};
  std::uint32_t last_ack_seq_{0};
  std::uint8_t last_ack_status_{0};
  std::uint32_t estimate_readers_{0};
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"calib-sim: plays a scenario variant over DDS to calib-task, in lock-step"};
  Options o;
  app.add_option("--scenario", o.sil.scenario_path, "Scenario TOML file (default: the paper's Table 3)")
      ->check(CLI::ExistingFile);
  app.add_option("--seed", o.seed, "Random seed (default: the scenario's)");
  app.add_option("--variant", o.sil.variant, "Monte Carlo variant index k");
  app.add_option("--n-st", o.n_st, "Number of star trackers (default: the scenario's)")->check(CLI::Range(1, 255));
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 230));
  app.add_option("--realtime-factor", o.realtime_factor,
                 "Pace the ticks at F x real time (gaps capped at 2 s); 0 = as fast as lock-step allows")
      ->check(CLI::Range(0.0, 1e6));
  app.add_option("--ack-timeout-s", o.ack_timeout_s, "Bound of the wait for each tick's ack")->check(CLI::Range(0.01, 3600.0));
  app.add_option("--discovery-timeout-s", o.discovery_timeout_s, "Bound of the wait for calib-task (and monitors)")
      ->check(CLI::Range(0.1, 3600.0));
  app.add_option("--wait-monitors", o.wait_monitors,
                 "Also wait until calib-task's estimate writer has matched this many readers")
      ->check(CLI::Range(0, 64));
  app.add_option("--linger-s", o.linger_s, "Keep the transient-local truth available this long after the run")
      ->check(CLI::Range(0.0, 3600.0));
  app.add_option("--progress-every", o.progress_every, "Print a progress line every N ticks (0: never)");
  app.add_flag("--quiet", o.quiet, "No progress lines");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  const char* uri = dds::ensure_cyclone_config();
  dds::SignalWatcher::block();
  try {
    if (app.count("--seed") > 0) o.sil.seed = o.seed;
    if (app.count("--n-st") > 0) o.sil.n_st = o.n_st;
    if (!o.quiet) {
      std::printf("calib-sim: domain %d, CYCLONEDDS_URI=%s%s\n", o.domain, uri,
                  dds::cyclone_config_from_user() ? " (user)" : " (repository config)");
      std::fflush(stdout);
    }
    sil::SilRun run = sil::make_sil_run(o.sil);
    const std::string cap = sil::check_capacities(run);
    if (!cap.empty()) {
      std::fprintf(stderr, "calib-sim: scenario exceeds calib-task's capacities: %s\n", cap.c_str());
      return 1;
    }
    auto sim = std::make_unique<Sim>(o, std::move(run));  // large object: on the heap (not flight code)
    return sim->main();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calib-sim: %s\n", e.what());
    return 1;
  }
}
