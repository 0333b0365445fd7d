// Per-marker onboard update and one scalar observer step.
//   ./build/tests/bench/bench_core --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "tails.hpp"
#include "calib/core/fuzzy_observer.hpp"
#include "calib/core/onboard_calibrator.hpp"
#include "calib/task/onboard_tuning.hpp"
#include "synthetic.hpp"

using namespace calib;

namespace {

std::vector<MarkerObservation> observations() {
  const auto s = synth::make_scene(Vec3(1.0, -0.7, 1.5) * 10.0 * kRadPerArcmin);
  std::vector<MarkerObservation> obs;
  for (size_t i = 0; i < s.images.size(); ++i)
    for (int m = 0; m < 2; ++m) obs.push_back(synth::observation(s, static_cast<int>(i), m));
  return obs;
}

void BM_OnboardUpdate(benchmark::State& state) {
  const auto obs = observations();
  OnboardConfig c;
  c.camera = CameraModel{6.0, 0.1, 0.1};
  c.P0 = Mat3::Identity() * 1e-4;
  c.observer = FuzzyObserverParams{6e-10, 1.0, Vec3::Zero()};
  c.max_iterations = static_cast<int>(state.range(0));
  OnboardCalibrator cal;
  cal.init(c);
  size_t k = 0;
  for (auto _ : state) {
    if (k % obs.size() == 0) cal.init(c);  // keep every pass comparable: same 24 markers from the prior
    benchmark::DoNotOptimize(cal.update(obs[k % obs.size()]));
    ++k;
  }
  state.counters["iterations_last"] = cal.counters().last_iterations;
}
BENCHMARK(BM_OnboardUpdate)->Arg(1)->Arg(6);

// The flight filter as calib-task runs it on Table 3 (make_onboard_config:
// tracker, GPS, focal and catalogue nuisances, 6 iterations, the innovation
// gate), with range(0) markers in view, each in its own catalogue-error slot.
// The slots are filled by a first pass over the scene; the timed updates then
// cycle through the images with every slot in use (the markers' centroids
// are exact, so the iteration count is the converged one). range(1) = 1: every
// round of images sees the markers under new ids, so once the 16 slots are
// full each update first recycles the least recently used one (a block in the
// middle of the state marginalised): the worst case. Each update is timed
// alone, for the median and the tails.
// motion: the 15 motion states on (docs/tracking.md section 2), every state in use.
void onboard_update(benchmark::State& state, bool motion) {
  using Clock = std::chrono::steady_clock;
  const int markers = static_cast<int>(state.range(0));
  const bool new_ids = state.range(1) == 1;
  const auto s = synth::make_scene(Vec3(1.0, -0.7, 1.5) * 10.0 * kRadPerArcmin, 12, 50e3, 5e3, 16);
  std::vector<MarkerObservation> obs;
  for (int i = 0; i < static_cast<int>(s.images.size()); ++i) {
    for (int m = 0; m < markers; ++m) {
      MarkerObservation o = synth::observation(s, i, m);
      o.image_id = static_cast<std::uint32_t>(i + 1);
      o.marker_id = static_cast<std::uint32_t>(m + 1);
      obs.push_back(o);
    }
  }
  SensorNoise noise;  // Table 3 (sim/scenarios/table3.toml)
  noise.star_tracker_sigma_rad = Vec3(5.0, 5.0, 12.0) * kRadPerArcsec;
  noise.gps_sigma_m = 3.0;
  noise.catalogue_sigma_m = 1.0 / std::sqrt(3.0);
  noise.image_sigma_m = 9e-6 / std::sqrt(3.0);
  noise.focal_rel_sigma = 0.0025;
  OnboardConfig c = make_onboard_config(noise, s.camera, Mat3::Identity());
  if (motion) c.motion = MotionModel{5880.0, 0.0, 2, 10.0 * kRadPerArcsec, 10.0 * kRadPerArcsec / 86400.0};
  OnboardCalibrator cal;
  cal.init(c);
  for (const MarkerObservation& o : obs) cal.update(o);
  std::uint32_t round = 1;  // later rounds are new images of the same markers
  size_t k = 0;
  std::vector<double> ns;
  ns.reserve(1 << 20);
  for (auto _ : state) {
    MarkerObservation o = obs[k % obs.size()];
    o.image_id += 100 * round;
    if (new_ids) o.marker_id += 100 * round;
    o.t_s = 1.0 * static_cast<double>(k);
    const auto t0 = Clock::now();
    benchmark::DoNotOptimize(cal.update(o));
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    state.SetIterationTime(dt);
    if (ns.size() < ns.capacity()) ns.push_back(dt * 1e9);
    if (++k % obs.size() == 0) ++round;
  }
  calib::bench::tail_counters(state, ns, "ns");
  state.counters["rejected"] = cal.counters().rejected_total;
  state.counters["recycled"] = cal.counters().marker_slots_recycled;
  state.counters["iterations_last"] = cal.counters().last_iterations;
}
void BM_OnboardUpdateFlight(benchmark::State& state) { onboard_update(state, false); }
BENCHMARK(BM_OnboardUpdateFlight)
    ->Args({2, 0})->Args({4, 0})->Args({8, 0})->Args({16, 0})->Args({16, 1})
    ->UseManualTime();
// The same with the motion states on: all 58 states in use from the start (11 marker slots).
void BM_OnboardUpdateMotion(benchmark::State& state) { onboard_update(state, true); }
BENCHMARK(BM_OnboardUpdateMotion)->Args({2, 0})->Args({16, 1})->UseManualTime();

// One round of the task's recovery over a full log (calib/task/calibration_task.hpp:
// kRecoveryLogEntries = 144 markers, 9 images of 16 as Table 3's flight filter
// sees them): rebuild() from init() with every entry, then innovation_nis() of
// each. A recovery is at most kMaxRecoveryDrops + 1 = 13 such rounds and one
// rebuild back, all in one step: the task's worst-case tick
// (docs/performance.md "The recovery's worst case"). range(1) = 0: the
// rebuild alone (the last step of an abandoned recovery).
void BM_RecoveryRound(benchmark::State& state) {
  const int entries = static_cast<int>(state.range(0));
  const bool residuals = state.range(1) == 1;
  const auto s = synth::make_scene(Vec3(1.0, -0.7, 1.5) * 10.0 * kRadPerArcmin, 12, 50e3, 5e3, 16);
  std::vector<MarkerObservation> obs;
  for (int i = 0; static_cast<int>(obs.size()) < entries; ++i) {
    for (int m = 0; m < 16 && static_cast<int>(obs.size()) < entries; ++m) {
      MarkerObservation o = synth::observation(s, i % static_cast<int>(s.images.size()), m);
      o.image_id = static_cast<std::uint32_t>(i + 1);
      o.marker_id = static_cast<std::uint32_t>(m + 1);
      o.t_s = static_cast<double>(obs.size());
      obs.push_back(o);
    }
  }
  std::vector<const MarkerObservation*> list;
  for (const MarkerObservation& o : obs) list.push_back(&o);
  SensorNoise noise;  // Table 3, as BM_OnboardUpdateFlight
  noise.star_tracker_sigma_rad = Vec3(5.0, 5.0, 12.0) * kRadPerArcsec;
  noise.gps_sigma_m = 3.0;
  noise.catalogue_sigma_m = 1.0 / std::sqrt(3.0);
  noise.image_sigma_m = 9e-6 / std::sqrt(3.0);
  noise.focal_rel_sigma = 0.0025;
  OnboardCalibrator cal;
  cal.init(make_onboard_config(noise, s.camera, Mat3::Identity()));
  double sum = 0.0;
  for (auto _ : state) {
    if (cal.rebuild(list.data(), entries) != Status::kOk) state.SkipWithError("rebuild failed");
    for (const MarkerObservation* o : list) {
      if (!residuals) break;
      double nis = 0.0;
      if (cal.innovation_nis(*o, nis) != Status::kOk) state.SkipWithError("innovation_nis failed");
      sum += nis;
    }
  }
  benchmark::DoNotOptimize(sum);
  state.counters["entries"] = entries;
}
BENCHMARK(BM_RecoveryRound)->Args({144, 1})->Args({144, 0})->Unit(benchmark::kMicrosecond);

void BM_ObserverScalarStep(benchmark::State& state) {
  FuzzyObserver obs;
  obs.reset(Vec3::Zero(), Mat3::Identity() * 1e-4);
  const FuzzyObserverParams p{6e-10, 1e-9, Vec3(1e-3, 1e-3, 4e-3)};
  const Vec3 h(0.3, -0.8, 0.05);
  double y = 1e-5;
  for (auto _ : state) {
    benchmark::DoNotOptimize(obs.update(h, y, p));
    y = -y;
  }
}
BENCHMARK(BM_ObserverScalarStep);

}  // namespace

BENCHMARK_MAIN();
