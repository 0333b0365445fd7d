#include "calib/ground/experiment.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "calib/core/rotations.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/georeference.hpp"
#include "calib/ground/known_marker_lsq.hpp"
#include "calib/ground/monte_carlo.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

namespace calib::ground {

namespace {

constexpr const char* kCalibrationMethods[] = {"lsq_once", "lsq_iterated", "paper_observer", "onboard"};

Vec3 theta_error_arcsec(const Mat3& C_true, const Mat3& C_est) {
  return rotation_difference(C_true, C_est) * kArcsecPerRad;
}

}  // namespace

ExperimentResult run_known_marker_experiment(const sim::ScenarioConfig& base, const ExperimentOptions& opt) {
  if (!base.catalogue.enabled) throw std::invalid_argument("scenario '" + base.name + "' has no marker catalogue");
  const auto t0 = std::chrono::steady_clock::now();
  ExperimentResult result;
  result.scenario = base.name;
  for (const int n_st : opt.n_st) {
    sim::ScenarioConfig cfg = base;
    cfg.star_tracker.count = n_st;
    cfg.seed = opt.seed;
    const sim::Simulator simulator(cfg);
    const SensorNoise noise = sensor_noise(cfg);

    const auto one_variant = [&](std::uint64_t k) {
      VariantOutcome out;
      const sim::VariantData v = simulator.run_variant(opt.seed, k);
      const CalibrationData d = assemble(v);
      if (d.sighting_count() == 0) throw std::runtime_error("no usable sighting");
      std::map<std::string, Mat3> C;
      C["lsq_once"] = lsq_once(d).C_EK;
      C["lsq_iterated"] = lsq_iterated(d, noise).C_EK;
      const OnboardConfig onboard = make_onboard_config(noise, v.camera_model, v.C_EK_model);
      C["onboard"] = replay_task(v, task_config_for(v, onboard)).estimate.C_EK;
      const OnboardConfig paper = make_paper_observer_config(noise, v.camera_model, v.C_EK_model,
                                                             cfg.misalignment.sigma_theta_rad);
      C["paper_observer"] = replay_task(v, task_config_for(v, paper)).estimate.C_EK;
      for (const auto& [name, c] : C) out[name] = theta_error_arcsec(v.truth.C_EK, c);

      const Mat3 bound = known_marker_bound(assemble_truth(v), v.truth.C_EK, noise);
      out["bound_variance"] = bound.diagonal() * kArcsecPerRad * kArcsecPerRad;

      if (opt.referencing) {
        const sim::VariantData ref = simulator.run_referencing_pass(opt.seed, k);
        const CalibrationData dref = assemble(ref);
        Vec3 r_true = Vec3::Zero();
        for (const auto& m : ref.truth.markers)
          if (m.marker_id == ref.referencing_object_id) r_true = m.r_J;
        for (const auto& [name, c] : C) {
          const auto g = georeference(dref, ref.referencing_object_id, c);
          if (!g) throw std::runtime_error("geo-referencing failed for " + name);
          out["ref:" + name] = g->r_J - r_true;
        }
      }
      return out;
    };

    ProgressOptions progress{opt.progress, cfg.name + " N_ST=" + std::to_string(n_st)};
    const auto outcomes = run_monte_carlo(opt.runs, opt.threads, one_variant, progress);

    for (const char* m : kCalibrationMethods) {
      const Statistics s = statistics(column(outcomes, m));
      result.calibration.push_back(TableRow{m, n_st, s.mean, s.std, s.n, "arcsec"});
    }
    // The bound: zero mean, the root of the variance bound averaged over the
    // variants' geometries.
    const Statistics b = statistics(column(outcomes, "bound_variance"));
    result.calibration.push_back(TableRow{"bound", n_st, Vec3::Zero(), b.mean.cwiseSqrt(), b.n, "arcsec"});
    if (opt.referencing) {
      for (const char* m : kCalibrationMethods) {
        const Statistics s = statistics(column(outcomes, std::string("ref:") + m));
        result.referencing.push_back(TableRow{m, n_st, s.mean, s.std, s.n, "m"});
      }
    }
  }
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

std::vector<TableRow> run_observer_ablation(const sim::ScenarioConfig& base, const ExperimentOptions& opt) {
  struct Variant {
    const char* name;
    bool nuisances;
    bool fuzzy;         // the paper's W
    int iterations;
    bool prior_from_theta;  // P-(0) = sigma_theta^2, else the flight default
  };
  static constexpr Variant kVariants[] = {
      {"paper_observer", false, true, 1, true},
      {"3state_W0_1it", false, false, 1, true},
      {"3state_W0_1it_wideP0", false, false, 1, false},
      {"3state_W_6it", false, true, 6, true},
      {"3state_W0_6it_wideP0", false, false, 6, false},
      {"onboard_1it", true, false, 1, false},
      {"onboard", true, false, 6, false},
  };
  std::vector<TableRow> rows;
  for (const int n_st : opt.n_st) {
    sim::ScenarioConfig cfg = base;
    cfg.star_tracker.count = n_st;
    const sim::Simulator simulator(cfg);
    const SensorNoise noise = sensor_noise(cfg);
    const auto one_variant = [&](std::uint64_t k) {
      VariantOutcome out;
      const sim::VariantData v = simulator.run_variant(opt.seed, k);
      for (const Variant& x : kVariants) {
        OnboardConfig c;
        if (x.nuisances) {
          c = make_onboard_config(noise, v.camera_model, v.C_EK_model);
        } else {
          c = make_paper_observer_config(noise, v.camera_model, v.C_EK_model,
                                         x.prior_from_theta ? cfg.misalignment.sigma_theta_rad
                                                            : OnboardTuning{}.prior_sigma_rad);
          if (!x.fuzzy) c.observer.W.setZero();
        }
        c.max_iterations = x.iterations;
        const CalibrationEstimate e = replay_task(v, task_config_for(v, c)).estimate;
        out[x.name] = theta_error_arcsec(v.truth.C_EK, e.C_EK);
        out[std::string(x.name) + ":P"] = e.P.diagonal() * kArcsecPerRad * kArcsecPerRad;
      }
      return out;
    };
    const auto outcomes = run_monte_carlo(opt.runs, opt.threads, one_variant,
                                          ProgressOptions{opt.progress, cfg.name + " ablation N_ST=" + std::to_string(n_st)});
    for (const Variant& x : kVariants) {
      const Statistics s = statistics(column(outcomes, x.name));
      rows.push_back(TableRow{x.name, n_st, s.mean, s.std, s.n, "arcsec"});
      // What the filter claims: the root of its mean variance, in the std columns.
      const Statistics p = statistics(column(outcomes, std::string(x.name) + ":P"));
      rows.push_back(TableRow{std::string(x.name) + " (P)", n_st, Vec3::Zero(), p.mean.cwiseSqrt(), p.n, "arcsec"});
    }
  }
  return rows;
}

}  // namespace calib::ground
