// The flight task in-process, on the Table 3 SIL run (sim/scenarios/table3.toml,
// variant 0): the time of a tick (its on_* calls and step()) by kind, with the
// tails, and the task's fixed memory: sizeof and the stack high-water mark of
// a whole run.
//   ./build/tests/bench/bench_task --benchmark_repetitions=3
// Run with --footprint to print the memory figures only.
#include <benchmark/benchmark.h>
#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "tails.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/sim/dds/sil_run.hpp"
#include "calib/sim/playback.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/task/calibration_task.hpp"
#include "calib/task/onboard_tuning.hpp"

using namespace calib;

namespace {

using Clock = std::chrono::steady_clock;

const sil::SilRun& table3() {
  static const sil::SilRun run = sil::make_sil_run(sil::SilOptions{});
  return run;
}

TaskConfig table3_config() {
  const sil::SilRun& run = table3();
  return ground::task_config_for(run.v,
                                 make_onboard_config(sim::sensor_noise(run.cfg), run.v.camera_model, run.v.C_EK_model),
                                 sim::sensor_noise(run.cfg));
}

// Plays whole runs; times the ticks that carry centroids (range(0) = 1) or
// the others (0). Each timed tick is its deliveries and step().
void BM_TaskTick(benchmark::State& state) {
  const bool images = state.range(0) == 1;
  const sil::SilRun& run = table3();
  const TaskConfig config = table3_config();
  auto task = std::make_unique<CalibrationTask>();
  const TaskSink sink{*task};
  std::vector<double> us;
  double updates = 0.0;
  for (auto _ : state) {
    task->init(config);
    task->load_catalogue(run.v.catalogue.data(), static_cast<int>(run.v.catalogue.size()));
    sim::PlaybackCursor cursor;
    for (const double tick : run.ticks) {
      const std::size_t centroids_before = cursor.delivered[kInputIndex<MarkerCentroid>];
      const std::uint32_t applied_before = task->health().centroids_applied;
      sim::PlaybackCursor peek = cursor;
      sim::deliver_until(run.v, tick, peek, [](const auto&) {});
      const bool has_image = peek.delivered[kInputIndex<MarkerCentroid>] > centroids_before;
      const auto t0 = Clock::now();
      task->begin_tick(tick);
      sim::deliver_until(run.v, tick, cursor, sink);
      task->step(tick);
      const double dt = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
      if (has_image == images) {
        us.push_back(dt);
        updates += task->health().centroids_applied - applied_before;
      }
    }
    benchmark::DoNotOptimize(task->estimate().theta_hat);
  }
  state.counters["updates_per_tick"] = us.empty() ? 0.0 : updates / static_cast<double>(us.size());
  calib::bench::tail_counters(state, us, "us");
}
BENCHMARK(BM_TaskTick)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(20);

// The stack the task needs: each phase is played on a thread whose stack is
// painted first; the deepest byte not still painted is the high-water mark.
// The figures include the playback loop's own frames and the thread start.
constexpr std::size_t kStackBytes = 1 << 20;
constexpr unsigned char kPaint = 0xA5;

CalibrationTask& footprint_task() {
  static CalibrationTask task;  // ~240 kB: not on the measured stack
  return task;
}

void* configure(void*) {
  const sil::SilRun& run = table3();
  CalibrationTask& task = footprint_task();
  task.init(table3_config());
  task.load_catalogue(run.v.catalogue.data(), static_cast<int>(run.v.catalogue.size()));
  return nullptr;
}

void* play_run(void*) {
  const sil::SilRun& run = table3();
  CalibrationTask& task = footprint_task();
  sim::PlaybackCursor cursor;
  const TaskSink sink{task};
  for (const double tick : run.ticks) {
    task.begin_tick(tick);
    sim::deliver_until(run.v, tick, cursor, sink);
    task.step(tick);
  }
  return nullptr;
}

// Bytes of stack `phase` used, or 0 if the thread could not start.
std::size_t stack_high_water(void* (*phase)(void*)) {
  std::vector<unsigned char> stack(kStackBytes, kPaint);
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstack(&attr, stack.data(), stack.size());
  pthread_t thread;
  const bool started = pthread_create(&thread, &attr, phase, nullptr) == 0;
  if (started) pthread_join(thread, nullptr);
  pthread_attr_destroy(&attr);
  if (!started) return 0;
  // The stack grows down from stack.data() + size: the first changed byte from the bottom.
  std::size_t untouched = 0;
  while (untouched < stack.size() && stack[untouched] == kPaint) ++untouched;
  return stack.size() - untouched;
}

int footprint() {
  (void)table3();  // built before the measured threads start
  const std::size_t init = stack_high_water(configure);
  const std::size_t run = stack_high_water(play_run);
  if (init == 0 || run == 0) return 1;
  std::printf("sizeof(CalibrationTask)    %zu bytes\n", sizeof(CalibrationTask));
  std::printf("sizeof(OnboardCalibrator)  %zu bytes\n", sizeof(OnboardCalibrator));
  std::printf("sizeof(Observer)           %zu bytes (58-state U-D filter)\n", sizeof(OnboardCalibrator::Observer));
  std::printf("stack, init + catalogue    %zu bytes\n", init);
  std::printf("stack, a whole Table 3 run %zu bytes (%zu ticks, %u marker updates)\n", run, table3().ticks.size(),
              footprint_task().health().centroids_applied);
  return 0;
}

}  // namespace

// Under AddressSanitizer (CALIB_SANITIZE) frames are padded and a hand-made
// thread stack is not one the sanitizer knows: no footprint there.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kMeasureStack = false;
#else
constexpr bool kMeasureStack = true;
#endif

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--footprint") == 0) return kMeasureStack ? footprint() : 0;
  }
  if (kMeasureStack && footprint() != 0) return 1;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
