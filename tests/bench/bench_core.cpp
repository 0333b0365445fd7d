// Per-marker onboard update and one scalar observer step.
//   ./build/tests/bench/bench_core --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <vector>

#include "calib/core/fuzzy_observer.hpp"
#include "calib/core/onboard_calibrator.hpp"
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
