// Latency over loopback DDS (docs/dds.md "Latency"). Not a unit test: figures,
// never assertions.
//
//   ./build/tests/bench/bench_dds_latency
//
// BM_CentroidToEstimate  a real calib-task process (spawned, --serve) and the
//     sim side in this process (LockStepPlayer), the Table 3 scenario, variant
//     0: for every tick with an image, the time from the first write of the
//     tick's samples (its star-tracker/GPS samples, the image's 16 centroids,
//     then the SimTick) to the arrival of the estimate that tick produced.
//     The other ticks are played untimed in between.
// BM_TickRoundTrip       the same rig, every tick: samples + SimTick -> TickAck,
//     from the start of tick k's first sample write to tick k's ack in the
//     sim's hands. The player runs as calib-sim does by default (ack-listener
//     mode: the ack reader's listener takes the ack and plays the next tick
//     at once, LockStepPlayer::play_on), so the interval is cut from the
//     player's trace (calib/dds/trace.hpp): kSimSamplesBegin -> kSimAckTaken
//     of each tick, both stamped on the thread that does the work. The ticks
//     are played in spans (the rest of a run, at most the iterations left),
//     and each iteration reports one tick's interval.
// BM_ImageTickRoundTrip  the same, image ticks only (the task publishes the
//     estimate, then the ack, then health): BM_CentroidToEstimate's ticks,
//     timed to the ack (ack-listener mode: each played alone, from the trace).
// BM_InProcessImageTick  the same image ticks without DDS: CalibrationTask
//     on_* + step() in this process (the compute share of the latency above).
// BM_DdsperfRoundTrip    Cyclone's own `ddsperf ping` / `ddsperf pong` between
//     two processes on the same machine, with the same config (the reference).
//
// Counters p50_us / p90_us / p99_us / max_us are over every timed iteration.
// CALIB_BENCH_TICK_IN_LOOP=1 runs calib-task with --tick-in-loop (the tick's
// work in the loop's thread instead of the tick reader's listener).
// CALIB_BENCH_TASK_ARGS="--opt value ..." adds options to calib-task's command
// line (e.g. "--heap-reserve-mb 0": glibc's malloc defaults).
// CALIB_BENCH_ACK_IN_LOOP=1 runs the player as calib-sim --ack-in-loop: each
// tick played and its ack waited for by this thread, which times it with
// steady_clock (the measurement before the ack listener). In both modes the
// ticks the other benchmarks play untimed are played as calib-sim plays them.
// BM_CentroidToEstimate in ack-listener mode: a span up to and including the
// next image tick, so that tick is played by the listener as calib-sim plays
// it; timed from its first sample write (the trace) to its estimate taken by
// this thread. BM_ImageTickRoundTrip: each image tick alone (a span of one).
//
// DDS Security (docs/security.md, "Cost"): with CALIB_DDS_SECURITY=PKI_DIR
// the player takes role `sim`, calib-task (which inherits the variable) role
// `task`, and each run's set-up goes through calib-sim's operator process.
// BM_CentroidToEstimate is then skipped: its estimate reader would share the
// player's participant, and role `sim` may not read the estimate.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <type_traits>
#include <unistd.h>
#include <vector>

#include "tails.hpp"
#include "image_ticks.hpp"
#include "calib/dds/entities.hpp"
#include "calib/dds/environment.hpp"
#include "calib/dds/security.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/dds/lockstep_player.hpp"
#include "process.hpp"
#include "calib/sim/dds/sil_run.hpp"
#include "calib/sim/playback.hpp"

using namespace calib;
using Clock = std::chrono::steady_clock;

namespace {

constexpr int kDomain = 170;

void set_env() {
  static const bool once = [] {
    const std::string tag = "bench-" + std::to_string(getpid());
    setenv("CALIB_DDS_TAG", tag.c_str(), 1);
    dds::ensure_cyclone_config();
    return true;
  }();
  (void)once;
}

const sil::SilRun& table3() {
  static const sil::SilRun run = sil::make_sil_run(sil::SilOptions{});
  return run;
}

std::string security_dir() {
  const char* d = dds::security_dir_from_env();
  return d != nullptr ? d : "";
}

bool env_on(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && v[0] == '1';
}

std::vector<std::string> task_args() {
  std::vector<std::string> a{CALIB_TASK_EXE, "--domain", std::to_string(kDomain), "--serve", "--quiet",
                             "--idle-timeout-s", "120"};
  if (const char* loop = std::getenv("CALIB_BENCH_TICK_IN_LOOP"); loop != nullptr && loop[0] == '1') {
    a.emplace_back("--tick-in-loop");
  }
  if (const char* more = std::getenv("CALIB_BENCH_TASK_ARGS"); more != nullptr) {
    std::istringstream words(more);
    for (std::string w; words >> w;) a.push_back(w);
  }
  return a;
}

// calib-task serving runs, and the sim side + (plain only) an estimate reader in this process.
struct Rig {
  test::Process task;
  sil::LockStepPlayer player{kDomain, security_dir(), CALIB_SIM_EXE};
  dds::Topic t_est;
  dds::Reader<calib_msg_CalibrationEstimate> r_est;
  dds::ReadCondition c_est;
  dds::WaitSet ws;
  dds::TakeBuffer<calib_msg_CalibrationEstimate, 8> buf;
  std::size_t k{0};
  bool ok{false};
  bool ack_listener{!env_on("CALIB_BENCH_ACK_IN_LOOP")};
  std::unique_ptr<dds::LatencyTrace> trace;  // ack-listener mode: the stamps of BM_TickRoundTrip's spans

  Rig()
      : task(task_args(), "/tmp/bench_dds_latency_task.log") {
    player.set_ack_listener(ack_listener);
    ok = task.started() && (!security_dir().empty() || estimate_reader()) && start();
  }
  ~Rig() {
    task.signal(SIGTERM);
    (void)task.wait_for(5.0);
  }

  bool estimate_reader() {
    t_est = dds::Topic::of<calib_msg_CalibrationEstimate>(player.participant());
    r_est = dds::Reader<calib_msg_CalibrationEstimate>(player.participant(), t_est);
    c_est = dds::ReadCondition(r_est);
    ws = dds::WaitSet(player.participant());
    return r_est.ok() && c_est.ok() && ws.ok() && ws.attach(c_est, 0) == DDS_RETCODE_OK;
  }
  bool start() {
    player.start_run(table3());
    k = 0;
    return player.wait_ready(30.0) == sil::LockStepPlayer::Wait::kOk;
  }
  // Plays tick k (samples, tick, ack); returns false on a failure.
  bool play_tick() {
    if (!player.publish_samples(k) || !player.publish_tick(k)) return false;
    const bool acked = player.wait_ack(static_cast<std::uint32_t>(k + 1), 10.0) == sil::LockStepPlayer::Wait::kOk;
    ++k;
    return acked;
  }
  bool next_run_if_done() { return k < player.tick_count() || start(); }
  // Untimed: plays up to tick `end` (exclusive, in this run), as calib-sim does.
  bool play_untimed(std::size_t end) {
    if (!ack_listener) {
      while (k < end)
        if (!play_tick()) return false;
      return true;
    }
    while (k < end) {
      if (!player.play_on(k, end) || player.wait_played(10.0) != sil::LockStepPlayer::Wait::kOk ||
          player.last_ack_status() != calib_msg_ACK_OK) {
        return false;
      }
      k = player.last_ack_seq();
    }
    return true;
  }
  // The first kSimSamplesBegin of tick `seq` of this run in the player's trace, or -1.
  std::int64_t samples_begin(std::uint32_t seq) const {
    for (std::uint32_t i = 0; i < trace->size(); ++i) {
      const dds::TraceStamp& s = trace->at(i);
      if (s.point == dds::TracePoint::kSimSamplesBegin && s.run == player.run_id() && s.seq == seq) return s.ns;
    }
    return -1;
  }
  void ensure_trace() {
    if (trace) return;
    trace = std::make_unique<dds::LatencyTrace>();
    player.set_trace(trace.get());
  }
  // Ack-listener mode: one span from tick k to the next image tick (included,
  // played by the listener unless it is tick k itself), as calib-sim plays
  // it; us = that tick's first sample write (the trace) -> its estimate taken
  // here (the same CLOCK_MONOTONIC). False on a failure.
  // Null, or what failed.
  const char* play_to_estimate_traced(const std::vector<bool>& image, double& us) {
    std::size_t img = 0;
    for (;;) {
      if (!next_run_if_done()) return "restart failed";
      img = bench::next_image_tick(image, k);
      if (img < player.tick_count()) break;
      if (!play_untimed(player.tick_count())) return "tick failed";  // a run's tail without an image
    }
    ensure_trace();
    trace->clear();
    const auto seq = static_cast<std::uint32_t>(img + 1);
    if (!player.play_on(k, img + 1)) return "write failed";
    if (!wait_estimate(seq)) return "no estimate";
    const std::int64_t taken = dds::LatencyTrace::now_ns();
    if (player.wait_played(10.0) != sil::LockStepPlayer::Wait::kOk || player.last_ack_seq() != seq) return "no ack";
    k = seq;
    const std::int64_t begin = samples_begin(seq);
    if (begin < 0 || taken < begin || trace->dropped() != 0) return "no trace stamp of the image tick";
    us = 1e-3 * static_cast<double>(taken - begin);
    return nullptr;
  }
  // Ack-listener mode: plays a span of at most `limit` ticks from tick k and
  // appends each tick's interval, first sample write -> ack taken, from the
  // player's trace. False on a failure.
  bool play_span_traced(std::size_t limit, std::vector<double>& us) {
    ensure_trace();
    trace->clear();
    const std::size_t k0 = k, end = std::min(player.tick_count(), k + limit);
    if (!player.play_on(k, end) || player.wait_played(10.0) != sil::LockStepPlayer::Wait::kOk) return false;
    k = player.last_ack_seq();
    if (k <= k0) return false;
    std::vector<std::int64_t> begin(k - k0, -1), taken(k - k0, -1);
    for (std::uint32_t i = 0; i < trace->size(); ++i) {
      const dds::TraceStamp& s = trace->at(i);
      if (s.run != player.run_id() || s.seq <= k0 || s.seq > k) continue;
      if (s.point == dds::TracePoint::kSimSamplesBegin) begin[s.seq - 1 - k0] = s.ns;
      if (s.point == dds::TracePoint::kSimAckTaken) taken[s.seq - 1 - k0] = s.ns;
    }
    for (std::size_t j = 0; j < begin.size(); ++j) {
      if (begin[j] < 0 || taken[j] < begin[j]) return false;
      us.push_back(1e-3 * static_cast<double>(taken[j] - begin[j]));
    }
    return trace->dropped() == 0;
  }
  bool wait_estimate(std::uint32_t tick_seq) {
    const auto end = Clock::now() + std::chrono::seconds(10);
    while (Clock::now() < end) {
      const dds_return_t n = buf.take(r_est);
      for (int i = 0; i < n; ++i)
        if (buf.valid(i) && buf[i].run_id == player.run_id() && buf[i].tick_seq == tick_seq) return true;
      if (n <= 0) (void)ws.wait(DDS_MSECS(100));
    }
    return false;
  }
};

void BM_CentroidToEstimate(benchmark::State& state) {
  set_env();
  if (!security_dir().empty()) {
    state.SkipWithError("secure profile: role sim may not read the estimate (see BM_ImageTickRoundTrip)");
    return;
  }
  Rig rig;
  if (!rig.ok) {
    state.SkipWithError("rig set-up failed (see /tmp/bench_dds_latency_task.log)");
    return;
  }
  const std::vector<bool> image = bench::image_ticks(table3());
  std::vector<double> us;
  if (rig.ack_listener) {
    for (auto _ : state) {
      double dt_us = 0.0;
      if (const char* failed = rig.play_to_estimate_traced(image, dt_us)) {
        state.SkipWithError(failed);
        return;
      }
      state.SetIterationTime(dt_us * 1e-6);
      us.push_back(dt_us);
    }
    calib::bench::tail_counters(state, us, "us");
    return;
  }
  for (auto _ : state) {
    // Untimed: play up to the next image tick.
    for (;;) {
      if (!rig.next_run_if_done()) {
        state.SkipWithError("restart failed");
        return;
      }
      if (image[rig.k]) break;
      if (!rig.play_untimed(bench::next_image_tick(image, rig.k))) {
        state.SkipWithError("tick failed");
        return;
      }
    }
    const std::uint32_t seq = static_cast<std::uint32_t>(rig.k + 1);
    const auto t0 = Clock::now();
    if (!rig.player.publish_samples(rig.k) || !rig.player.publish_tick(rig.k) || !rig.wait_estimate(seq)) {
      state.SkipWithError("no estimate");
      return;
    }
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    state.SetIterationTime(dt);
    us.push_back(dt * 1e6);
    if (rig.player.wait_ack(seq, 10.0) != sil::LockStepPlayer::Wait::kOk) {
      state.SkipWithError("no ack");
      return;
    }
    ++rig.k;
  }
  calib::bench::tail_counters(state, us, "us");
}
BENCHMARK(BM_CentroidToEstimate)->UseManualTime()->Unit(benchmark::kMicrosecond)->Iterations(360);

void BM_TickRoundTrip(benchmark::State& state) {
  set_env();
  Rig rig;
  if (!rig.ok) {
    state.SkipWithError("rig set-up failed");
    return;
  }
  std::vector<double> us;
  if (rig.ack_listener) {
    std::size_t next = 0;
    for (auto _ : state) {
      if (next == us.size()) {
        const auto left = static_cast<std::size_t>(state.max_iterations - state.iterations());
        if (!rig.next_run_if_done() || !rig.play_span_traced(std::max<std::size_t>(1, left), us)) {
          state.SkipWithError("tick span failed");
          return;
        }
      }
      state.SetIterationTime(us[next++] * 1e-6);
    }
    us.resize(next);
    calib::bench::tail_counters(state, us, "us");
    return;
  }
  for (auto _ : state) {
    if (!rig.next_run_if_done()) {
      state.SkipWithError("restart failed");
      return;
    }
    const auto t0 = Clock::now();
    if (!rig.play_tick()) {
      state.SkipWithError("tick failed");
      return;
    }
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    state.SetIterationTime(dt);
    us.push_back(dt * 1e6);
  }
  calib::bench::tail_counters(state, us, "us");
}
BENCHMARK(BM_TickRoundTrip)->UseManualTime()->Unit(benchmark::kMicrosecond)->Iterations(5000);

void BM_ImageTickRoundTrip(benchmark::State& state) {
  set_env();
  Rig rig;
  if (!rig.ok) {
    state.SkipWithError("rig set-up failed");
    return;
  }
  const std::vector<bool> image = bench::image_ticks(table3());
  std::vector<double> us;
  for (auto _ : state) {
    // Untimed: play up to the next image tick.
    while (rig.next_run_if_done() && !image[rig.k]) {
      if (!rig.play_untimed(bench::next_image_tick(image, rig.k))) {
        state.SkipWithError("tick failed");
        return;
      }
    }
    if (rig.ack_listener) {  // the image tick alone, timed from the player's trace as in BM_TickRoundTrip
      const std::size_t before = us.size();
      if (!rig.next_run_if_done() || !rig.play_span_traced(1, us) || us.size() != before + 1) {
        state.SkipWithError("image tick failed");
        return;
      }
      state.SetIterationTime(us.back() * 1e-6);
      continue;
    }
    const auto t0 = Clock::now();
    if (!rig.play_tick()) {
      state.SkipWithError("image tick failed");
      return;
    }
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    state.SetIterationTime(dt);
    us.push_back(dt * 1e6);
  }
  calib::bench::tail_counters(state, us, "us");
}
BENCHMARK(BM_ImageTickRoundTrip)->UseManualTime()->Unit(benchmark::kMicrosecond)->Iterations(360);

void BM_InProcessImageTick(benchmark::State& state) {
  const sil::SilRun& run = table3();
  const std::vector<bool> image = bench::image_ticks(run);
  const OnboardConfig onboard = make_onboard_config(sim::sensor_noise(run.cfg), run.v.camera_model, run.v.C_EK_model);
  const TaskConfig config = ground::task_config_for(run.v, onboard, sim::sensor_noise(run.cfg));
  auto task = std::make_unique<CalibrationTask>();
  sim::PlaybackCursor cursor;
  std::size_t k = run.ticks.size();
  std::vector<double> us;
  const TaskSink sink{*task};
  for (auto _ : state) {
    for (;;) {
      if (k >= run.ticks.size()) {
        task->init(config);
        task->load_catalogue(run.v.catalogue.data(), static_cast<int>(run.v.catalogue.size()));
        cursor = sim::PlaybackCursor{};
        k = 0;
      }
      if (image[k]) break;
      sim::deliver_until(run.v, run.ticks[k], cursor, sink);
      task->step(run.ticks[k]);
      ++k;
    }
    const auto t0 = Clock::now();
    sim::deliver_until(run.v, run.ticks[k], cursor, sink);
    task->step(run.ticks[k]);
    benchmark::DoNotOptimize(task->estimate().theta_hat);
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    state.SetIterationTime(dt);
    us.push_back(dt * 1e6);
    ++k;
  }
  calib::bench::tail_counters(state, us, "us");
}
BENCHMARK(BM_InProcessImageTick)->UseManualTime()->Unit(benchmark::kMicrosecond)->Iterations(360);

// ddsperf ping/pong (Debian cyclonedds-tools), same config, its own domain:
//   ddsperf -i D pong          and      ddsperf -i D -D 10 ping
// The per-second lines of the ping side give mean/50%/90%/99% round-trip times;
// reported: the median over the seconds of each statistic.
void BM_DdsperfRoundTrip(benchmark::State& state) {
  set_env();
#ifndef CALIB_DDSPERF_EXE
  state.SkipWithError("ddsperf not found at configure time");
  return;
#else
  // ddsperf is Cyclone's, not ours: it loads CYCLONEDDS_URI unchecked, so the check is made here.
  if (const char* bad = dds::cyclone_config_error()) {
    state.SkipWithError(bad);
    return;
  }
  const int seconds = static_cast<int>(state.range(0));
  std::map<std::string, std::vector<double>> stats;
  for (auto _ : state) {
    test::Process pong({CALIB_DDSPERF_EXE, "-i", std::to_string(kDomain + 1), "pong"}, "/tmp/bench_ddsperf_pong.log");
    test::Process ping({CALIB_DDSPERF_EXE, "-i", std::to_string(kDomain + 1), "-D", std::to_string(seconds), "ping"},
                       "/tmp/bench_ddsperf_ping.log");
    const auto rc = ping.wait_for(seconds + 20.0);
    pong.signal(SIGTERM);
    (void)pong.wait_for(5.0);
    if (!rc.has_value()) {
      state.SkipWithError("ddsperf ping did not finish");
      return;
    }
    const std::regex line(R"(size (\d+) mean ([0-9.]+)us min ([0-9.]+)us 50% ([0-9.]+)us 90% ([0-9.]+)us 99% ([0-9.]+)us max ([0-9.]+)us cnt (\d+))");
    std::stringstream ss(ping.log());
    std::string l;
    double total_cnt = 0;
    while (std::getline(ss, l)) {
      std::smatch m;
      if (!std::regex_search(l, m, line)) continue;
      stats["mean"].push_back(std::stod(m[2]));
      stats["p50"].push_back(std::stod(m[4]));
      stats["p90"].push_back(std::stod(m[5]));
      stats["p99"].push_back(std::stod(m[6]));
      stats["max"].push_back(std::stod(m[7]));
      total_cnt += std::stod(m[8]);
    }
    if (stats["p50"].empty()) {
      state.SkipWithError("no ddsperf latency lines (see /tmp/bench_ddsperf_ping.log)");
      return;
    }
    const auto med = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[v.size() / 2];
    };
    state.SetIterationTime(med(stats["p50"]) * 1e-6);
    state.counters["mean_us"] = med(stats["mean"]);
    state.counters["p50_us"] = med(stats["p50"]);
    state.counters["p90_us"] = med(stats["p90"]);
    state.counters["p99_us"] = med(stats["p99"]);
    state.counters["max_us"] = *std::max_element(stats["max"].begin(), stats["max"].end());
    state.counters["samples"] = total_cnt;
  }
#endif
}
BENCHMARK(BM_DdsperfRoundTrip)->Arg(10)->UseManualTime()->Unit(benchmark::kMicrosecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
