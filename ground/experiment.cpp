#include "calib/ground/experiment.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <iterator>
#include <optional>
#include <stdexcept>

#include "calib/core/scoring.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/estimators.hpp"
#include "calib/ground/georeference.hpp"
#include "calib/ground/known_marker_lsq.hpp"
#include "calib/ground/monte_carlo.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

namespace calib::ground {

TableRow error_row(const std::string& method, int n_st, const std::vector<Vec3>& errors, const std::string& units) {
  const Statistics s = statistics(errors);
  return TableRow{method, n_st, s.mean, s.std, s.n, units};
}

TableRow variance_row(const std::string& method, int n_st, const std::vector<Vec3>& variances,
                      const std::string& units) {
  const Statistics s = statistics(variances);
  return TableRow{method, n_st, Vec3::Zero(), s.mean.cwiseSqrt(), s.n, units};
}

namespace {

constexpr std::size_t kKnownCount = kKnownMarkerEstimatorCount;

// One known-marker variant, a field per row, each estimator at its index in kKnownMarkerEstimators.
struct KnownOutcome {
  std::array<Vec3, kKnownCount> theta_error_arcsec;
  Vec3 bound_variance_arcsec2;
  std::array<std::optional<Vec3>, kKnownCount> referencing_error_m;  // if requested
  VariantOutcome record;  // the same and what each estimator reported, for the per-variant CSV
};

// What every variant of one tracker count shares.
struct KnownRun {
  const sim::Simulator& simulator;
  const SensorNoise& noise;
  const ExperimentOptions& opt;
  double sigma_theta_rad;
};

// The referencing object located in its own pass with each estimator's C_EK.
void georeference_object(const KnownRun& run, std::uint64_t k, const std::array<Mat3, kKnownCount>& C,
                         KnownOutcome& out) {
  const sim::VariantData ref = run.simulator.run_referencing_pass(run.opt.seed, k);
  const CalibrationData dref = assemble(ref);
  Vec3 r_true = Vec3::Zero();
  for (const auto& m : ref.truth.markers)
    if (m.marker_id == ref.referencing_object_id) r_true = m.r_J;
  for (std::size_t i = 0; i < kKnownCount; ++i) {
    const auto g = georeference(dref, ref.referencing_object_id, C[i]);
    if (!g) throw std::runtime_error(std::string("geo-referencing failed for ") + kKnownMarkerEstimators[i].name);
    out.referencing_error_m[i] = g->r_J - r_true;
    out.record.methods[i].referencing_error_m = out.referencing_error_m[i];
  }
}

KnownOutcome known_marker_variant(const KnownRun& run, std::uint64_t k) {
  KnownOutcome out;
  const sim::VariantData v = run.simulator.run_variant(run.opt.seed, k);
  const CalibrationData d = assemble(v);
  if (d.sighting_count() == 0) throw std::runtime_error("no usable sighting");
  const KnownMarkerVariant in{v, d, run.noise, run.sigma_theta_rad};
  out.record = variant_record(v);
  std::array<Mat3, kKnownCount> C;
  for (std::size_t i = 0; i < kKnownCount; ++i) {
    const EstimatorResult e = kKnownMarkerEstimators[i].estimate(in);
    C[i] = e.C_EK;
    out.record.methods.push_back(method_outcome(e, v.truth.C_EK));
    out.theta_error_arcsec[i] = out.record.methods.back().error_arcsec;
  }
  out.bound_variance_arcsec2 = variance_arcsec2(known_marker_bound(assemble_truth(v), v.truth.C_EK, run.noise));
  out.record.bound_sigma_arcsec = out.bound_variance_arcsec2.cwiseSqrt();
  if (run.opt.referencing) georeference_object(run, k, C, out);
  return out;
}

void tabulate_known(const std::vector<KnownOutcome>& outcomes, int n_st, bool referencing, ExperimentResult& result) {
  for (std::size_t i = 0; i < kKnownCount; ++i) {
    result.calibration.push_back(error_row(kKnownMarkerEstimators[i].name, n_st,
                                           column(outcomes, &KnownOutcome::theta_error_arcsec, i), "arcsec"));
  }
  result.calibration.push_back(
      variance_row(kBoundRow, n_st, column(outcomes, &KnownOutcome::bound_variance_arcsec2), "arcsec"));
  if (!referencing) return;
  for (std::size_t i = 0; i < kKnownCount; ++i) {
    result.referencing.push_back(error_row(kKnownMarkerEstimators[i].name, n_st,
                                           column(outcomes, &KnownOutcome::referencing_error_m, i), "m"));
  }
}

}  // namespace

ExperimentResult run_known_marker_experiment(const sim::ScenarioConfig& base, const ExperimentOptions& opt) {
  if (!base.catalogue.enabled) throw std::invalid_argument("scenario '" + base.name + "' has no marker catalogue");
  const auto t0 = std::chrono::steady_clock::now();
  ExperimentResult result;
  result.scenario = base.name;
  result.methods = method_names(kKnownMarkerEstimators);
  for (const int n_st : opt.n_st) {
    sim::ScenarioConfig cfg = base;
    cfg.star_tracker.count = n_st;
    cfg.seed = opt.seed;
    const sim::Simulator simulator(cfg);
    const SensorNoise noise = sensor_noise(cfg);
    const KnownRun run{simulator, noise, opt, cfg.misalignment.sigma_theta_rad};
    const auto outcomes = run_monte_carlo(opt.runs, opt.threads,
                                          [&](std::uint64_t k) { return known_marker_variant(run, k); },
                                          ProgressOptions{opt.progress, cfg.name + " N_ST=" + std::to_string(n_st)});
    tabulate_known(outcomes, n_st, opt.referencing, result);
    append_records(outcomes, result.variants);
  }
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

namespace {

// The onboard filter's ingredients, from the paper's observer to the flight default.
struct FilterVariant {
  const char* name;
  bool nuisances;
  bool fuzzy;             // the paper's W
  int iterations;
  bool prior_from_theta;  // P-(0) = sigma_theta^2, else the flight default
};
constexpr FilterVariant kFilterVariants[] = {
    {"paper_observer", false, true, 1, true},
    {"3state_W0_1it", false, false, 1, true},
    {"3state_W0_1it_wideP0", false, false, 1, false},
    {"3state_W_6it", false, true, 6, true},
    {"3state_W0_6it_wideP0", false, false, 6, false},
    {"onboard_1it", true, false, 1, false},
    {"onboard", true, false, 6, false},
};
constexpr std::size_t kFilterVariantCount = std::size(kFilterVariants);

struct AblationOutcome {
  std::array<Vec3, kFilterVariantCount> error_arcsec;
  std::array<Vec3, kFilterVariantCount> variance_arcsec2;  // what the filter's P claims
  VariantOutcome record;
};

OnboardConfig filter_config(const FilterVariant& x, const SensorNoise& noise, const sim::VariantData& v,
                            double sigma_theta_rad) {
  OnboardConfig c;
  if (x.nuisances) {
    c = make_onboard_config(noise, v.camera_model, v.C_EK_model);
  } else {
    c = make_paper_observer_config(noise, v.camera_model, v.C_EK_model,
                                   x.prior_from_theta ? sigma_theta_rad : OnboardTuning{}.prior_sigma_rad);
    if (!x.fuzzy) c.observer.W.setZero();
  }
  c.max_iterations = x.iterations;
  return c;
}

}  // namespace

ExperimentResult run_observer_ablation(const sim::ScenarioConfig& base, const ExperimentOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  ExperimentResult result;
  result.scenario = base.name;
  result.methods = method_names(kFilterVariants);
  std::vector<TableRow>& rows = result.calibration;
  for (const int n_st : opt.n_st) {
    sim::ScenarioConfig cfg = base;
    cfg.star_tracker.count = n_st;
    const sim::Simulator simulator(cfg);
    const SensorNoise noise = sensor_noise(cfg);
    const auto one_variant = [&](std::uint64_t k) {
      AblationOutcome out;
      const sim::VariantData v = simulator.run_variant(opt.seed, k);
      out.record = variant_record(v);
      for (std::size_t i = 0; i < kFilterVariantCount; ++i) {
        const OnboardConfig c = filter_config(kFilterVariants[i], noise, v, cfg.misalignment.sigma_theta_rad);
        const CalibrationEstimate e = replay_task(v, task_config_for(v, c, noise)).estimate;
        out.record.methods.push_back(method_outcome(task_result(e), v.truth.C_EK));
        out.error_arcsec[i] = out.record.methods.back().error_arcsec;
        out.variance_arcsec2[i] = variance_arcsec2(e.P);
      }
      return out;
    };
    const auto outcomes = run_monte_carlo(opt.runs, opt.threads, one_variant,
                                          ProgressOptions{opt.progress, cfg.name + " ablation N_ST=" + std::to_string(n_st)});
    for (std::size_t i = 0; i < kFilterVariantCount; ++i) {
      const std::string name = kFilterVariants[i].name;
      rows.push_back(error_row(name, n_st, column(outcomes, &AblationOutcome::error_arcsec, i), "arcsec"));
      // What the filter claims: the root of its mean variance, in the std columns.
      rows.push_back(
          variance_row(name + " (P)", n_st, column(outcomes, &AblationOutcome::variance_arcsec2, i), "arcsec"));
    }
    append_records(outcomes, result.variants);
  }
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace calib::ground
