// The weighted batch of known markers on one Table 3 variant with all 16
// markers per area (576 sightings, 36 images, 48 markers): the linearisation,
// the structured solve of its normal equations, the whole Gauss-Newton and the bound.
//   ./build/tests/bench/bench_batch --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <string>

#include "calib/ground/calibration_data.hpp"
#include "calib/ground/known_marker_lsq.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

using namespace calib;
using namespace calib::ground;

namespace {

struct Variant {
  sim::VariantData v;
  CalibrationData d;
  SensorNoise noise;
};

const Variant& variant() {
  static const Variant x = [] {
    const sim::ScenarioConfig cfg = sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/table3_all16.toml");
    Variant out{sim::Simulator(cfg).run_variant(cfg.seed, 0), {}, sensor_noise(cfg)};
    out.d = assemble(out.v);
    return out;
  }();
  return x;
}

void BM_LineariseKnownMarkers(benchmark::State& state) {
  const Variant& x = variant();
  for (auto _ : state) benchmark::DoNotOptimize(linearise_known_markers(x.d, x.v.C_EK_model, x.noise));
}
BENCHMARK(BM_LineariseKnownMarkers)->Unit(benchmark::kMicrosecond);

void BM_WeightedNormalEquations(benchmark::State& state) {
  const Variant& x = variant();
  const KnownMarkerRows rows = linearise_known_markers(x.d, x.v.C_EK_model, x.noise);
  for (auto _ : state) benchmark::DoNotOptimize(weighted_normal_equations(rows));
  state.counters["rows"] = static_cast<double>(2 * rows.rows.size());
}
BENCHMARK(BM_WeightedNormalEquations)->Unit(benchmark::kMicrosecond);

void BM_LsqIterated(benchmark::State& state) {
  const Variant& x = variant();
  int iterations = 0;
  for (auto _ : state) {
    const BatchEstimate b = lsq_iterated(x.d, x.noise);
    iterations = b.iterations;
    benchmark::DoNotOptimize(b);
  }
  state.counters["gauss_newton_iterations"] = iterations;
}
BENCHMARK(BM_LsqIterated)->Unit(benchmark::kMillisecond);

void BM_KnownMarkerBound(benchmark::State& state) {
  const Variant& x = variant();
  const CalibrationData truth = assemble_truth(x.v);
  for (auto _ : state) benchmark::DoNotOptimize(known_marker_bound(truth, x.v.truth.C_EK, x.noise));
}
BENCHMARK(BM_KnownMarkerBound)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
