// The DDS path cut into its parts (docs/performance.md "DDS path breakdown").
// Not a unit test: figures, never assertions.
//
//   ./build-rel/tests/bench/bench_dds_breakdown [--runs N] [--keep DIR]
//
// The rig of bench_dds_latency (a real `calib-task --serve` process on domain
// 211, the sim side in this process, the Table 3 scenario, variant 0), with
// the latency trace on in both processes (calib/dds/trace.hpp): calib-task
// gets CALIB_DDS_TRACE, the player and this process's estimate reader stamp
// into one ring here. N runs (default 4, 1264 ticks each, 36 with an
// estimate) are played tick by tick: samples, SimTick, then (ticks with an
// estimate) the estimate taken, then the ack. At the end calib-task is stopped,
// its stamps read and joined with ours by (run, seq) (breakdown.hpp), and the
// median and 90th percentile of each part are printed as a Markdown table.
// --keep DIR leaves both traces there as CSV. CALIB_BENCH_TICK_IN_LOOP=1
// runs calib-task with --tick-in-loop (the tick in the loop's thread, the
// mode before the listener; docs/performance.md "DDS path breakdown").
// The player runs as calib-sim does by default, in ack-listener mode: the
// ticks are played by the ack reader's listener in spans
// (LockStepPlayer::play_on) that end at a tick with an estimate, whose
// estimate this thread takes before it waits for the span's end. Then "sim: waitset
// wake-up" is 0 (no thread is woken: the listener that took the ack delivery
// takes the ack) and "sim: take the ack" is the listener's lock and take.
// CALIB_BENCH_ACK_IN_LOOP=1: every tick played and waited for by this thread
// (calib-sim --ack-in-loop, the parts as before).
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <type_traits>
#include <unistd.h>
#include <vector>

#include "breakdown.hpp"
#include "image_ticks.hpp"
#include "calib/dds/entities.hpp"
#include "calib/dds/environment.hpp"
#include "calib/dds/node.hpp"
#include "calib/dds/trace.hpp"
#include "calib/sim/dds/lockstep_player.hpp"
#include "calib/sim/dds/sil_run.hpp"
#include "calib/sim/playback.hpp"
#include "process.hpp"

using namespace calib;

namespace {

constexpr int kDomain = 211;

struct EstimateReader {
  dds::Topic topic;
  dds::Reader<calib_msg_CalibrationEstimate> reader;
  dds::ReadCondition cond;
  dds::WaitSet ws;
  dds::TakeBuffer<calib_msg_CalibrationEstimate, 8> buf;

  bool create(const dds::Participant& p, dds::LatencyTrace* trace) {
    topic = dds::Topic::of<calib_msg_CalibrationEstimate>(p);
    reader = dds::Reader<calib_msg_CalibrationEstimate>(p, topic);
    cond = dds::ReadCondition(reader);
    ws = dds::WaitSet(p);
    return reader.ok() && cond.ok() && ws.ok() && ws.attach(cond, 0) == DDS_RETCODE_OK &&
           dds::install_delivery_stamp(reader.get(), trace, dds::TracePoint::kEstimateDelivered) == DDS_RETCODE_OK;
  }
  // Until the estimate of (run, seq) is taken, at most 10 s.
  bool wait(std::uint32_t run, std::uint32_t seq) {
    const double end = dds::wall_now() + 10.0;
    while (dds::wall_now() < end) {
      const dds_return_t n = buf.take(reader);
      for (int i = 0; i < n; ++i)
        if (buf.valid(i) && buf[i].run_id == run && buf[i].tick_seq == seq) return true;
      if (n <= 0) (void)ws.wait(DDS_MSECS(100));
    }
    return false;
  }
};

void print_table(const std::vector<bench::TickParts>& ticks) {
  std::vector<double> rt, rt_img, est;
  for (const auto& t : ticks) {
    rt.push_back(t.round_trip_us);
    if (t.has_estimate) {
      rt_img.push_back(t.round_trip_us);
      est.push_back(t.to_estimate_us);
    }
  }
  std::printf("| part | all ticks p50 | p90 | on the round trip | ticks with an estimate p50 | p90 | on centroid -> estimate |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (int p = 0; p < bench::kPartCount; ++p) {
    std::vector<double> all, img;
    std::size_t on_rt = 0, on_est = 0;
    for (const auto& t : ticks) {
      if (!t.present[p]) continue;
      all.push_back(t.us[p]);
      on_rt += t.on_round_trip[p] ? 1 : 0;
      if (t.has_estimate) {
        img.push_back(t.us[p]);
        on_est += t.on_to_estimate[p] ? 1 : 0;
      }
    }
    const std::size_t n_all = all.size(), n_img = img.size();
    const auto cell = [](std::vector<double>& v, double q) {
      char s[32];
      if (v.empty()) return std::string("-");
      std::snprintf(s, sizeof s, "%.1f", bench::quantile(v, q));
      return std::string(s);
    };
    std::printf("| %s | %s | %s | %zu/%zu | %s | %s | %zu/%zu |\n", bench::part_name(p), cell(all, 0.5).c_str(),
                cell(all, 0.9).c_str(), on_rt, n_all, cell(img, 0.5).c_str(), cell(img, 0.9).c_str(), on_est, n_img);
  }
  const std::size_t n_rt = rt.size(), n_img = rt_img.size();
  std::printf("| **tick round trip** (samples + tick -> ack) | %.1f | %.1f | %zu ticks | %.1f | %.1f | |\n",
              bench::quantile(rt, 0.5), bench::quantile(rt, 0.9), n_rt, bench::quantile(rt_img, 0.5),
              bench::quantile(rt_img, 0.9));
  std::printf("| **centroid -> estimate** | | | | %.1f | %.1f | %zu ticks |\n", bench::quantile(est, 0.5),
              bench::quantile(est, 0.9), n_img);
}

int usage() {
  std::fputs("usage: bench_dds_breakdown [--runs N (1..20, default 4)] [--keep DIR]\n", stderr);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 4;
  std::string keep;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--runs") == 0 && i + 1 < argc) {
      runs = std::atoi(argv[++i]);
      if (runs < 1 || runs > 20) return usage();
    } else if (std::strcmp(argv[i], "--keep") == 0 && i + 1 < argc) {
      keep = argv[++i];
    } else {
      return usage();
    }
  }
  const std::string tag = "breakdown-" + std::to_string(getpid());
  setenv("CALIB_DDS_TAG", tag.c_str(), 1);
  dds::ensure_cyclone_config();
  if (const char* bad = dds::cyclone_config_error()) {
    std::fprintf(stderr, "bench_dds_breakdown: %s\n", bad);
    return 1;
  }
  const std::string dir = keep.empty() ? "/tmp" : keep;
  const std::string task_csv = dir + "/bench_dds_breakdown_task_" + std::to_string(getpid()) + ".csv";
  setenv("CALIB_DDS_TRACE", task_csv.c_str(), 1);

  const sil::SilRun run = sil::make_sil_run(sil::SilOptions{});
  const std::vector<bool> image = bench::image_ticks(run);
  auto trace = std::make_unique<dds::LatencyTrace>();
  std::vector<std::string> task_args{CALIB_TASK_EXE, "--domain", std::to_string(kDomain), "--serve", "--quiet",
                                     "--idle-timeout-s", "120"};
  if (const char* loop = std::getenv("CALIB_BENCH_TICK_IN_LOOP"); loop != nullptr && loop[0] == '1') {
    task_args.emplace_back("--tick-in-loop");
  }
  test::Process task(task_args, "/tmp/bench_dds_breakdown_task.log");
  unsetenv("CALIB_DDS_TRACE");
  sil::LockStepPlayer player(kDomain, "", CALIB_SIM_EXE);
  const char* ack_in_loop = std::getenv("CALIB_BENCH_ACK_IN_LOOP");
  player.set_ack_listener(ack_in_loop == nullptr || ack_in_loop[0] != '1');
  player.set_trace(trace.get());
  EstimateReader est;
  if (!task.started() || !est.create(player.participant(), trace.get())) {
    std::fputs("bench_dds_breakdown: rig set-up failed\n", stderr);
    return 1;
  }
  for (int r = 0; r < runs; ++r) {
    const std::uint32_t id = player.start_run(run);
    if (player.wait_ready(30.0) != sil::LockStepPlayer::Wait::kOk) {
      std::fprintf(stderr, "bench_dds_breakdown: calib-task not ready (%s)\n", player.readiness().c_str());
      return 1;
    }
    const std::size_t n = player.tick_count();
    for (std::size_t k = 0; k < n;) {
      // Ack-listener mode: a span up to and including the next tick with an
      // estimate (played by the listener unless it is tick k); loop mode: tick k.
      const std::size_t img = bench::next_image_tick(image, k);
      const bool listener = player.ack_listener();
      if (!player.play_on(k, listener ? std::min(n, img + 1) : k + 1)) return 1;
      const auto seq = static_cast<std::uint32_t>(img + 1);
      if (img < n && (listener || img == k)) {
        if (!est.wait(id, seq)) {
          std::fprintf(stderr, "bench_dds_breakdown: no estimate for tick %u\n", seq);
          return 1;
        }
        trace->stamp(dds::TracePoint::kEstimateTaken, id, seq);
      }
      if (player.wait_played(10.0) != sil::LockStepPlayer::Wait::kOk || player.last_ack_seq() <= k) {
        std::fprintf(stderr, "bench_dds_breakdown: no ack for tick %u\n", player.played());
        return 1;
      }
      k = player.last_ack_seq();
    }
  }
  player.set_trace(nullptr);
  task.signal(SIGTERM);
  const auto rc = task.wait_for(10.0);
  std::vector<dds::TraceStamp> stamps;
  if (!rc.has_value() || *rc != 0 || !bench::read_trace_csv(task_csv, stamps)) {
    std::fprintf(stderr, "bench_dds_breakdown: no trace from calib-task (%s, /tmp/bench_dds_breakdown_task.log)\n",
                 task_csv.c_str());
    return 1;
  }
  const std::size_t task_stamps = stamps.size();
  for (std::uint32_t i = 0; i < trace->size(); ++i) stamps.push_back(trace->at(i));
  if (!keep.empty()) (void)trace->write_csv((keep + "/bench_dds_breakdown_sim.csv").c_str());
  else std::remove(task_csv.c_str());
  std::size_t incomplete = 0;
  const std::vector<bench::TickParts> ticks = bench::breakdown(stamps, &incomplete);
  std::printf("%d runs of %zu ticks; stamps: %zu task, %u sim (%u dropped); %zu ticks joined, %zu incomplete\n\n",
              runs, run.ticks.size(), task_stamps, trace->size(), trace->dropped(), ticks.size(), incomplete);
  print_table(ticks);
  return 0;
}
