#pragma once
// Monte Carlo of the unknown-marker case (paper Tables 1 and 2): every
// estimator of kUnknownMarkerEstimators (ground/estimators.hpp: lsq_once
// (eqs 4, 5), paper_observer (eqs 6, 7), bundle_adjustment) and the bound on
// the same variants, for every tracker count; optionally the geo-referencing of
// the referencing object (Table 2) and of every marker of its area in a separate
// pass (Simulator::run_referencing_pass) with each method's refined C_EK.
#include <iosfwd>
#include <string>
#include <vector>

#include "calib/ground/bundle_adjustment.hpp"
#include "calib/ground/experiment.hpp"
#include "calib/ground/unknown_markers.hpp"
#include "calib/sim/config.hpp"

namespace calib::ground {

struct UnknownMarkerOptions {
  PairingRule pairing{PairingRule::paper()};
  PaperObserverTuning observer{};   // prior_sigma_rad is taken from the scenario
  BundleAdjustmentOptions ba{};
};

// Per tracker count, one estimator that reports its solver (bundle_adjustment).
struct SolverTally {
  std::string method;
  int n_st{1};
  int converged{0};      // variants whose solver reported convergence
  int covariance_ok{0};  // ... and a covariance
  double mean_iterations{0.0};
};

struct UnknownExperimentResult {
  ExperimentResult table;                // calibration (Table 1, arcsec), referencing (Table 2, metres)
  std::vector<TableRow> area_markers;    // every marker of the referencing area, pooled (metres)
  std::vector<TableRow> area_markers_rms;  // the same, rms per axis (in `std`, mean = 0)
  std::vector<SolverTally> solvers;
};

// Rows of `table.calibration`: one per estimator, bound (zero mean; root of
// the bound's variance averaged over the variants), then each estimator's
// covariance row (ba_covariance: root of the BA's own reported variance, averaged).
// Rows of `table.referencing` (if opt.referencing): one per estimator,
// true_C_EK (georeference() with the true alignment: the referencing pass's
// own floor), bound (the georeference() error predicted at the truth by linear
// propagation of the referencing pass's sensor errors plus a theta error with
// the unknown-marker bound's covariance). `area_markers`: one per estimator, bound.
UnknownExperimentResult run_unknown_marker_experiment(const sim::ScenarioConfig& cfg, const ExperimentOptions& opt,
                                                      const UnknownMarkerOptions& uopt = {});

// Plain-text table of the area's markers (mean, std, rms per axis).
void print_area_markers(std::ostream& os, const std::string& title, const UnknownExperimentResult& r);

}  // namespace calib::ground
