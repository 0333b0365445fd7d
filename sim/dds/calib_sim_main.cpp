// calib-sim: plays one variant of a scenario (or, with --replay DIR, a data
// set of docs/data-format.md) over DDS to calib-task, in
// lock-step (docs/dds.md): the samples of tick k, then SimTick k with the
// cumulative sample counts, then wait for TickAck k before tick k+1.
// With --security DIR (default $CALIB_DDS_SECURITY) its participant has role
// `sim`, and it starts itself once more per run as `calib-sim
// --operator-stdin`, the participant with role `operator` that alone may
// write config and catalogue (sim/dds/operator_process.hpp; docs/security.md).
//
// Exit codes: 0 done (every tick acknowledged OK), 1 setup error (also a
// participant refused by DDS Security), 2 bad
// arguments, 3 task not ready in time, 4 ack timeout, 5 done but some ticks
// were not acknowledged OK, 6 done but acks came from a second writer (another
// calib-task or a rogue: ambiguous), 130 interrupted (SIGINT/SIGTERM).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdarg>
#include <cstdio>
#include <exception>
#include <string>
#include <thread>
#include <unistd.h>

#include "calib/common/build_info.hpp"
#include "calib/sim/cli_checks.hpp"
#include "calib/dds/environment.hpp"
#include "calib/dds/node.hpp"
#include "calib/dds/protocol.hpp"
#include "calib/dds/security.hpp"
#include "calib/dds/signals.hpp"
#include "calib/sim/dds/lockstep_player.hpp"
#include "calib/sim/dds/operator_process.hpp"
#include "calib/sim/dds/sil_run.hpp"

using namespace calib;

namespace {

struct Options {
  sil::SilOptions sil;
  std::string replay;  // a data-set folder instead of a scenario
  std::uint64_t seed{0};
  int n_st{0};
  int domain{0};
  std::string security_dir;
  double realtime_factor{0.0};
  double ack_timeout_s{10.0};
  double discovery_timeout_s{30.0};
  int wait_monitors{0};
  int wait_recorders{0};
  double linger_s{0.0};
  int progress_every{200};
  bool quiet{false};
  bool operator_stdin{false};
  bool ack_in_loop{false};  // the main thread waits for each ack (the mode before the ack listener)
  std::vector<double> onboard_rw{0.0};  // --onboard-rw: one value (every axis) or three (x, y, z)
};

// --onboard-rw's values as the three axes' (one value: the same on each). False for two.
bool onboard_rw_axes(const std::vector<double>& v, Vec3& out) {
  if (v.size() == 1) {
    out = Vec3::Constant(v[0]);
    return true;
  }
  if (v.size() != 3) return false;
  out = Vec3(v[0], v[1], v[2]);
  return true;
}

// This executable, for the operator process of a secure run.
std::string self_exe() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
}

void say(const Options& o, const char* fmt, ...) __attribute__((format(printf, 2, 3)));
void say(const Options& o, const char* fmt, ...) {
  if (o.quiet) return;
  std::printf("calib-sim: ");
  va_list ap;
  va_start(ap, fmt);
  std::vprintf(fmt, ap);
  va_end(ap);
  std::printf("\n");
  std::fflush(stdout);
}

// Exit code of a run that stops early; kGoOn while it goes on, kResume when a
// restarted task resumed (play on from player.resume_tick()).
constexpr int kGoOn = -1;
constexpr int kResume = -2;

int wait_for_task(const Options& o, sil::LockStepPlayer& player, const dds::SignalWatcher& signals) {
  switch (player.wait_ready(o.discovery_timeout_s, o.wait_monitors, &signals)) {
    case sil::LockStepPlayer::Wait::kOk: break;
    case sil::LockStepPlayer::Wait::kInterrupted: return 130;
    case sil::LockStepPlayer::Wait::kResumed:  // only wait_ack resumes; not an outcome of wait_ready
      std::fprintf(stderr, "calib-sim: unexpected resume before the run started\n");
      return 1;
    case sil::LockStepPlayer::Wait::kWriteFailed:  // only wait_played's; not an outcome of wait_ready
      std::fprintf(stderr, "calib-sim: unexpected write failure before the run started\n");
      return 1;
    case sil::LockStepPlayer::Wait::kSetupFailed:
      std::fprintf(stderr, "calib-sim: the operator process could not publish the run set-up (its reason above)\n");
      return 1;
    case sil::LockStepPlayer::Wait::kTimeout:
      std::fprintf(stderr, "calib-sim: calib-task not ready within %.1f s (%s; %d monitor(s) wanted)\n",
                   o.discovery_timeout_s, player.readiness().c_str(), o.wait_monitors);
      return 3;
  }
  say(o, "calib-task ready; playing (%s)",
      !player.ack_listener() ? "each ack waited for in the main thread: --ack-in-loop"
                    : "the next tick played from the ack reader's listener");
  return kGoOn;
}

// What a wait for tick seq's ack came to: kGoOn with the ack in (its status
// checked by acked()), kResume, or the exit code.
int ack_outcome(const Options& o, const sil::SilRun& run, std::uint32_t seq, sil::LockStepPlayer::Wait w,
                sil::LockStepPlayer& player, const dds::SignalWatcher& signals) {
  switch (w) {
    case sil::LockStepPlayer::Wait::kOk: return kGoOn;
    case sil::LockStepPlayer::Wait::kInterrupted: return 130;
    case sil::LockStepPlayer::Wait::kSetupFailed: return 1;
    case sil::LockStepPlayer::Wait::kWriteFailed:
      std::fprintf(stderr, "calib-sim: write failed at tick %u\n", seq);
      return 1;
    case sil::LockStepPlayer::Wait::kTimeout:
      std::fprintf(stderr, "calib-sim: no ack for tick %u (t = %.3f s) within %.1f s\n", seq, run.ticks[seq - 1],
                   o.ack_timeout_s);
      return 4;
    case sil::LockStepPlayer::Wait::kResumed:
      say(o, "calib-task restarted and resumed its checkpoint after tick %zu: playing on from tick %zu",
          player.resume_tick(), player.resume_tick() + 1);
      player.rewind(player.resume_tick());
      if (player.wait_matched(o.ack_timeout_s, &signals) != sil::LockStepPlayer::Wait::kOk) {
        std::fprintf(stderr, "calib-sim: the resumed calib-task's readers did not match within %.1f s\n",
                     o.ack_timeout_s);
        return 4;
      }
      return kResume;
  }
  return 1;
}

// The ack of tick seq is in: counts one that is not OK in not_ok, prints progress.
void acked(const Options& o, const sil::SilRun& run, std::uint32_t seq, const sil::LockStepPlayer& player,
           std::size_t& not_ok) {
  if (player.last_ack_status() != calib_msg_ACK_OK) {
    ++not_ok;
    std::fprintf(stderr, "calib-sim: tick %u acknowledged '%s'\n", seq,
                 dds::to_string(static_cast<dds::AckStatus>(player.last_ack_status())));
  }
  if (o.progress_every > 0 && (seq % static_cast<std::uint32_t>(o.progress_every) == 0 || seq == run.ticks.size())) {
    say(o, "tick %u/%zu t = %.2f s", seq, run.ticks.size(), run.ticks[seq - 1]);
  }
}

// --ack-in-loop: tick k, its samples, the SimTick, then (lock-step) its ack
// before the next tick, all from this thread.
int play_tick(const Options& o, const sil::SilRun& run, std::size_t k, sil::LockStepPlayer& player,
              const dds::SignalWatcher& signals, std::size_t& not_ok) {
  const std::uint32_t seq = static_cast<std::uint32_t>(k + 1);
  if (!player.publish_samples(k) || !player.publish_tick(k)) {
    std::fprintf(stderr, "calib-sim: write failed at tick %u\n", seq);
    return 1;
  }
  const int rc = ack_outcome(o, run, seq, player.wait_ack(seq, o.ack_timeout_s, &signals), player, signals);
  if (rc == kGoOn) acked(o, run, seq, player, not_ok);
  return rc;
}

// The ack listener's span from tick k: up to the next tick with a progress
// line (its ack comes back here, as every unusual one does), the end of the
// run, or tick k alone when --realtime-factor paces each tick from here.
std::size_t span_end(const Options& o, const sil::SilRun& run, std::size_t k) {
  if (o.realtime_factor > 0.0) return k + 1;
  if (o.progress_every <= 0) return run.ticks.size();
  const std::size_t every = static_cast<std::size_t>(o.progress_every);
  return std::min(run.ticks.size(), (k / every + 1) * every);
}

// The default: tick k from here, the next ticks of its span from the ack
// listener; *next is the next tick to play from here.
int play_span(const Options& o, const sil::SilRun& run, std::size_t k, sil::LockStepPlayer& player,
              const dds::SignalWatcher& signals, std::size_t& not_ok, std::size_t* next) {
  if (!player.play_on(k, span_end(o, run, k))) {
    std::fprintf(stderr, "calib-sim: write failed at tick %zu\n", k + 1);
    return 1;
  }
  const sil::LockStepPlayer::Wait w = player.wait_played(o.ack_timeout_s, &signals);
  const std::uint32_t seq = w == sil::LockStepPlayer::Wait::kOk ? player.last_ack_seq() : player.played();
  const int rc = ack_outcome(o, run, seq, w, player, signals);
  if (rc == kGoOn) {
    acked(o, run, seq, player, not_ok);
    *next = seq;
  }
  return rc;
}

// --realtime-factor: sleeps until tick k is due (gaps between passes capped at 2 s of sim time).
void pace(const Options& o, const sil::SilRun& run, std::size_t k, double& next_wall) {
  if (o.realtime_factor <= 0.0 || k == 0) return;
  next_wall += std::min(run.ticks[k] - run.ticks[k - 1], 2.0) / o.realtime_factor;
  const double sleep = next_wall - dds::wall_now();
  if (sleep > 0) std::this_thread::sleep_for(std::chrono::duration<double>(sleep));
}

int play_ticks(const Options& o, const sil::SilRun& run, sil::LockStepPlayer& player,
               const dds::SignalWatcher& signals) {
  const double t0 = dds::wall_now();
  double next_wall = t0;
  std::size_t not_ok = 0;
  for (std::size_t k = 0; k < run.ticks.size();) {
    pace(o, run, k, next_wall);
    if (signals.requested()) return 130;
    std::size_t next = k + 1;
    const int rc = o.ack_in_loop ? play_tick(o, run, k, player, signals, not_ok)
                                 : play_span(o, run, k, player, signals, not_ok, &next);
    if (rc == kResume) {
      k = player.resume_tick();
      continue;
    }
    if (rc != kGoOn) return rc;
    k = next;
  }
  const double wall = dds::wall_now() - t0;
  say(o, "done: %zu ticks in %.3f s wall (%.1f us per tick), %zu not OK, %zu resume(s) of a restarted task",
      run.ticks.size(), wall, 1e6 * wall / static_cast<double>(std::max<std::size_t>(1, run.ticks.size())), not_ok,
      player.resumes());
  if (player.foreign_acks() > 0) {
    std::fprintf(stderr,
                 "calib-sim: %zu acks of this run came from a second writer (another calib-task or a rogue on the "
                 "domain) and were ignored: the run is ambiguous\n",
                 player.foreign_acks());
    return 6;
  }
  return not_ok == 0 ? 0 : 5;
}

int play(const Options& o, const sil::SilRun& run) {
  sil::LockStepPlayer player(o.domain, o.security_dir, self_exe());
  player.set_wait_recorders(o.wait_recorders);
  player.set_ack_listener(!o.ack_in_loop);
  dds::SignalWatcher signals;
  signals.start(player.guard());
  const std::uint32_t run_id = player.start_run(run);
  say(o,
      "run 0x%08x: scenario '%s', seed %llu, variant %llu, %d tracker(s), %zu ticks, %zu star-tracker / %zu GPS / "
      "%zu centroid samples, %zu catalogue entries",
      run_id, run.cfg.name.c_str(), static_cast<unsigned long long>(run.seed),
      static_cast<unsigned long long>(run.v.k), run.v.n_trackers, run.ticks.size(), run.v.star_tracker.size(),
      run.v.gps.size(), run.v.centroids.size(), run.v.catalogue.size());
  int rc = wait_for_task(o, player, signals);
  if (rc != kGoOn) return rc;
  rc = play_ticks(o, run, player, signals);
  if (rc != 0 && rc != 5) return rc;
  if (o.linger_s > 0.0) {
    say(o, "lingering %.1f s (truth and config stay available)", o.linger_s);
    const double end = dds::wall_now() + o.linger_s;
    while (dds::wall_now() < end && !signals.requested()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  player.flush(DDS_SECS(1));
  signals.stop();
  return rc;
}

// The run to play: a scenario variant or a data set (--scenario, --replay, --seed, --variant, --n-st).
void add_run_options(CLI::App& app, Options& o) {
  CLI::Option* scenario =
      app.add_option("--scenario", o.sil.scenario_path, "Scenario TOML file (the paper's Table 3 by default)")
          ->check(CLI::ExistingFile)
          ->capture_default_str();
  app.add_option("--replay", o.replay,
                 "Play this data set (docs/data-format.md) instead of a scenario variant: its streams, set-up and "
                 "catalogue on the rig's ticks")
      ->check(CLI::ExistingDirectory)
      ->excludes(scenario);
  app.add_option("--seed", o.seed, "Random seed (default: the scenario's)")->check(sim::unsigned_decimal());
  app.add_option("--variant", o.sil.variant, "Monte Carlo variant index k")->check(sim::unsigned_decimal())->capture_default_str();
  app.add_option("--n-st", o.n_st, "Number of star trackers (default: the scenario's)")->check(CLI::Range(1, calib::kMaxTrackers));
}

// The rig: DDS, pacing, the waits and their bounds, what is printed.
void add_link_options(CLI::App& app, Options& o) {
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 230))->capture_default_str();
  app.add_option("--security", o.security_dir,
                 "DDS Security: the PKI directory whose role 'sim' this process takes, and 'operator' its "
                 "operator process (docs/security.md); empty: plain (no security)")
      ->envname(dds::kSecurityEnv);
  app.add_option("--realtime-factor", o.realtime_factor,
                 "Pace the ticks at F x real time (gaps capped at 2 s); 0 = as fast as lock-step allows")
      ->check(sim::finite_in(0.0, 1e6))->capture_default_str();
  app.add_option("--ack-timeout-s", o.ack_timeout_s, "Bound of the wait for each tick's ack")
      ->check(sim::finite_in(0.01, 3600.0))->capture_default_str();
  app.add_option("--discovery-timeout-s", o.discovery_timeout_s, "Bound of the wait for calib-task (and monitors)")
      ->check(sim::finite_in(0.1, 3600.0))->capture_default_str();
  app.add_option("--wait-monitors", o.wait_monitors,
                 "Also wait until calib-task's estimate writer has matched this many readers")
      ->check(CLI::Range(0, 64))->capture_default_str();
  app.add_option("--wait-recorders", o.wait_recorders,
                 "Also wait until every sensor and tick writer has matched this many readers besides calib-task's "
                 "(calib-ground record: a recorder must not miss the first samples)")
      ->check(CLI::Range(0, 64))->capture_default_str();
  app.add_option("--linger-s", o.linger_s, "Keep the transient-local truth available this long after the run")
      ->check(sim::finite_in(0.0, 3600.0))->capture_default_str();
  app.add_option("--progress-every", o.progress_every, "Print a progress line every N ticks (0: never)")
      ->check(CLI::Range(0, 1000000))->capture_default_str();
  app.add_flag("--quiet", o.quiet, "No progress lines");
  app.add_flag("--ack-in-loop", o.ack_in_loop,
               "Wait for each tick's ack in the main thread and play the next tick from there (the mode before the "
               "ack listener; default: the ack reader's listener plays the next tick on an OK ack, docs/dds.md)");
}

// The onboard filter's tuning options (each refused with --replay: a data set is played as it is).
struct OnboardOptions {
  CLI::Option* rw;
  CLI::Option* harmonic;
  CLI::Option* rate;
  [[nodiscard]] bool given() const { return rw->count() > 0 || harmonic->count() > 0 || rate->count() > 0; }
};

OnboardOptions add_onboard_options(CLI::App& app, Options& o) {
  // The onboard filter's tuning for a moving theta (docs/tracking.md), in the
  // units of calib-ground campaign; the bounds are the config topic's.
  CLI::Option* rw = app.add_option("--onboard-rw", o.onboard_rw,
                                   "Onboard filter: random walk of theta, arcsec/sqrt(hour): one value for every axis or "
                                   "three (x y z); 0 = constant theta")
                        ->expected(1, 3)->check(sim::finite_in(0.0, 120.0))->capture_default_str();
  CLI::Option* harmonic =
      app.add_option("--onboard-harmonic", o.sil.onboard_harmonic_sigma_arcsec,
                     "Onboard filter: two orbital harmonics of theta as states, prior sigma of each coefficient, arcsec "
                     "(0 = none)")
          ->check(sim::finite_in(0.0, 200.0))->capture_default_str();
  CLI::Option* rate = app.add_option("--onboard-harmonic-rate", o.sil.onboard_rate_sigma_arcsec_per_day,
                                     "Onboard filter: a rate state of theta, prior sigma, arcsec/day (0 = none)")
                          ->check(sim::finite_in(0.0, 170.0))->capture_default_str();
  return {rw, harmonic, rate};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"calib-sim: plays a scenario variant over DDS to calib-task, in lock-step"};
  app.set_version_flag("--version", std::string("calib-sim ") + calib::version() + " (" + calib::git_describe() + ")");
  app.footer(
      "Exit codes: 0 done, every tick acknowledged OK; 1 set-up error (also a participant refused by DDS Security);\n"
      "2 bad arguments; 3 calib-task not ready in time; 4 ack timeout; 5 done, some tick not acknowledged OK;\n"
      "6 done, but acks came from a second writer (another calib-task or a rogue: ambiguous); 130 interrupted.\n"
      "Environment: CYCLONEDDS_URI (default: the repository's loopback config), CALIB_DDS_TAG (discovery tag),\n"
      "CALIB_DDS_SECURITY (default of --security).");
  Options o;
  add_run_options(app, o);
  add_link_options(app, o);
  const OnboardOptions onboard = add_onboard_options(app, o);
  app.add_flag("--operator-stdin", o.operator_stdin,
               "Internal (secure runs): publish the run set-up read from stdin as role 'operator', until stdin closes");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (!onboard_rw_axes(o.onboard_rw, o.sil.onboard_rw_arcsec_per_sqrt_hour)) {
    std::fprintf(stderr, "calib-sim: --onboard-rw takes one value (every axis) or three (x y z)\n");
    return 2;
  }
  const char* uri = dds::ensure_cyclone_config();
  if (const char* bad = dds::cyclone_config_error()) {
    std::fprintf(stderr, "calib-sim: %s\n", bad);
    return 1;
  }
  dds::SignalWatcher::block();  // before Cyclone's threads exist; the player's watcher takes them
  if (o.operator_stdin) return sil::run_operator_stdin(o.domain, o.security_dir);
  try {
    if (app.count("--seed") > 0) o.sil.seed = o.seed;
    if (app.count("--n-st") > 0) o.sil.n_st = o.n_st;
    if (!o.quiet) {
      std::printf("calib-sim: domain %d, CYCLONEDDS_URI=%s%s%s\n", o.domain, uri,
                  dds::cyclone_config_from_user() ? " (user)" : " (repository config)",
                  o.security_dir.empty() ? "" : (", security " + o.security_dir).c_str());
      std::fflush(stdout);
    }
    if (!o.replay.empty() && (app.count("--seed") > 0 || app.count("--variant") > 0 || app.count("--n-st") > 0 ||
                              onboard.given())) {
      std::fprintf(stderr, "calib-sim: --replay plays a data set as it is: no --seed, --variant, --n-st or --onboard-*\n");
      return 2;
    }
    const sil::SilRun run = o.replay.empty() ? sil::make_sil_run(o.sil) : sil::make_replay_run(sim::read_dataset(o.replay));
    const std::string cap = sil::check_capacities(run);
    if (!cap.empty()) {
      std::fprintf(stderr, "calib-sim: the scenario does not fit calib-task: %s\n", cap.c_str());
      return 1;
    }
    return play(o, run);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calib-sim: %s\n", e.what());
    return 1;
  }
}
