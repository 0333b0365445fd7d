#pragma once
// The ground estimators, each registered once, in the order of the report's
// rows: the name the tables and JSON print, the function that refines C_EK
// from one Monte Carlo variant, and what else it reports (its outcome fields).
// A new estimator is one entry. The experiments run every entry, hold its
// outcomes at its position in fixed arrays, and generate their rows from these
// tables; code that means one estimator names it through estimator_name(),
// which does not compile for a name the table does not have.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/core/scoring.hpp"
#include "calib/core/types.hpp"
#include "calib/ground/experiment.hpp"
#include "calib/ground/bundle_adjustment.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/known_marker_lsq.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/ground/unknown_markers.hpp"
#include "calib/sim/variant.hpp"

namespace calib::ground {

// Rows printed beside the estimators' that are not estimators: the bound
// (zero mean; the root of its variance averaged over the variants) and the
// geo-referencing floor with the true alignment.
inline constexpr const char* kBoundRow = "bound";
inline constexpr const char* kTrueAlignmentRow = "true_C_EK";

// ---- Known markers (Tables 3, 4, 5)

// What a known-marker estimator sees of one variant.
struct KnownMarkerVariant {
  const sim::VariantData& variant;  // the sensor streams the onboard task replays
  const CalibrationData& data;      // the same, assembled per image
  const SensorNoise& noise;
  double sigma_theta_rad;           // the scenario's prior of theta (the paper's observer's P-(0))
};

// An iterative solver's account of one run.
struct SolverStatus {
  bool converged{false};
  bool covariance_ok{false};
  int iterations{0};
};

// What an estimator returns for one variant: the refined C_EK and what else it reports.
struct EstimatorResult {
  Mat3 C_EK{Mat3::Identity()};
  std::optional<Mat3> covariance;          // of theta, rad^2: the one it claims, when it is a calibrated one
  std::optional<SolverStatus> solver;      // iterative solvers
  std::optional<std::uint32_t> rejected;   // marker updates rejected (the flight task's calibrator)
};

// One variant's outcome of an estimator, for the per-variant CSV: its error
// against the truth and what it reported (sigma from its covariance, in arcsec).
inline MethodOutcome method_outcome(const EstimatorResult& e, const Mat3& C_EK_true) {
  MethodOutcome m;
  m.error_arcsec = calibration_residual_arcsec(C_EK_true, e.C_EK);
  if (e.covariance) m.sigma_arcsec = sigma_arcsec(*e.covariance);
  if (e.solver) {
    m.converged = e.solver->converged;
    m.iterations = e.solver->iterations;
  }
  m.rejected = e.rejected;
  return m;
}

// A variant's record before its estimators ran.
inline VariantOutcome variant_record(const sim::VariantData& v) {
  VariantOutcome r;
  r.n_st = v.n_trackers;
  r.variant = v.k;
  r.theta_true_arcsec = v.truth.theta * kArcsecPerRad;
  return r;
}

// The records of one tracker count's outcomes (each with a `record`), in variant order.
template <class Outcome>
void append_records(const std::vector<Outcome>& outcomes, std::vector<VariantOutcome>& records) {
  for (const Outcome& o : outcomes) records.push_back(o.record);
}

// The names of an estimator table (anything with `name`), in its order.
template <class Table>
std::vector<std::string> method_names(const Table& table) {
  std::vector<std::string> names;
  for (const auto& e : table) names.emplace_back(e.name);
  return names;
}

// The flight task's estimate as an estimator's result (its P, its rejections).
inline EstimatorResult task_result(const CalibrationEstimate& e) { return EstimatorResult{e.C_EK, e.P, {}, e.rejected}; }

struct KnownMarkerEstimator {
  const char* name;
  EstimatorResult (*estimate)(const KnownMarkerVariant&);
};

inline constexpr std::array kKnownMarkerEstimators{
    // The paper's LSQ of (10), linearised once at C*_EK (its covariance is in
    // units of an unmodelled row variance: not claimed).
    KnownMarkerEstimator{"lsq_once", [](const KnownMarkerVariant& x) { return EstimatorResult{lsq_once(x.data).C_EK, {}, {}, {}}; }},
    KnownMarkerEstimator{"lsq_iterated",
                         [](const KnownMarkerVariant& x) {
                           const BatchEstimate b = lsq_iterated(x.data, x.noise);
                           return EstimatorResult{b.C_EK, b.covariance, SolverStatus{b.converged, true, b.iterations}, {}};
                         }},
    // The paper's observer (11) as its text describes it, run by the flight task.
    KnownMarkerEstimator{"paper_observer",
                         [](const KnownMarkerVariant& x) {
                           const sim::VariantData& v = x.variant;
                           const OnboardConfig c =
                               make_paper_observer_config(x.noise, v.camera_model, v.C_EK_model, x.sigma_theta_rad);
                           return task_result(replay_task(v, task_config_for(v, c, x.noise)).estimate);
                         }},
    // The flight default (docs/onboard_filter.md).
    KnownMarkerEstimator{"onboard",
                         [](const KnownMarkerVariant& x) {
                           const sim::VariantData& v = x.variant;
                           const OnboardConfig c = make_onboard_config(x.noise, v.camera_model, v.C_EK_model);
                           return task_result(replay_task(v, task_config_for(v, c, x.noise)).estimate);
                         }},
};
inline constexpr std::size_t kKnownMarkerEstimatorCount = kKnownMarkerEstimators.size();

// ---- Unknown markers (Tables 1, 2)

struct UnknownMarkerVariant {
  const CalibrationData& data;
  const std::vector<std::uint32_t>& markers;  // the calibration markers
  const SensorNoise& noise;
  const PaperObserverTuning& observer;        // prior_sigma_rad from the scenario
  const PairingRule& pairing;
  const BundleAdjustmentOptions& ba;
};

struct UnknownMarkerEstimator {
  const char* name;
  EstimatorResult (*estimate)(const UnknownMarkerVariant&);
  const char* covariance_row;  // row of the root of the claimed variance, averaged; nullptr: none
  bool reports_solver;         // convergence, covariance and iterations counted per tracker count
};

inline constexpr std::array kUnknownMarkerEstimators{
    // The paper's LSQ of (4), (5) at C*_EK.
    UnknownMarkerEstimator{"lsq_once",
                           [](const UnknownMarkerVariant& x) {
                             return EstimatorResult{unknown_lsq_once(x.data, x.markers, x.pairing).C_EK, {}, {}, {}};
                           },
                           nullptr, false},
    // The paper's observer of (6), (7).
    UnknownMarkerEstimator{
        "paper_observer",
        [](const UnknownMarkerVariant& x) {
          return EstimatorResult{
              unknown_paper_observer(x.data, x.markers, x.noise, x.observer, x.pairing).C_EK, {}, {}, {}};
        },
        nullptr, false},
    UnknownMarkerEstimator{"bundle_adjustment",
                           [](const UnknownMarkerVariant& x) {
                             const BundleAdjustmentResult r = bundle_adjust(x.data, x.markers, x.noise, x.ba);
                             EstimatorResult e{r.C_EK, {}, SolverStatus{r.converged, r.covariance_ok, r.iterations},
                                               {}};
                             if (r.covariance_ok) e.covariance = r.covariance;
                             return e;
                           },
                           "ba_covariance", true},
};
inline constexpr std::size_t kUnknownMarkerEstimatorCount = kUnknownMarkerEstimators.size();

// ---- Checks of the tables

// `name` of a registered estimator of `table`; a name it does not have does not compile.
template <class Estimator, std::size_t N>
consteval const char* estimator_name(const std::array<Estimator, N>& table, std::string_view name) {
  for (const Estimator& e : table) {
    if (name == e.name) return e.name;
  }
  throw "not a registered estimator";
}

// GCC cannot compare a function's address in a constant expression when it
// instruments addresses (-fsanitize=address): the sanitizer build checks the
// names only; the normal build checks both.
#ifdef __SANITIZE_ADDRESS__
inline constexpr bool kCheckEstimatorPointers = false;
#else
inline constexpr bool kCheckEstimatorPointers = true;
#endif

// Every name once, none the name of a reference row, every estimator a function.
template <class Estimator, std::size_t N>
constexpr bool is_consistent(const std::array<Estimator, N>& table) {
  for (std::size_t i = 0; i < N; ++i) {
    const std::string_view name = table[i].name;
    if (name.empty() || name == kBoundRow || name == kTrueAlignmentRow) return false;
    if (kCheckEstimatorPointers && table[i].estimate == nullptr) return false;
    for (std::size_t j = 0; j < i; ++j) {
      if (name == table[j].name) return false;
    }
  }
  return true;
}
static_assert(is_consistent(kKnownMarkerEstimators));
static_assert(is_consistent(kUnknownMarkerEstimators));

// A covariance P (rad^2) as per-axis variances in arcsec^2: what the tables
// average over the variants before taking the root.
inline Vec3 variance_arcsec2(const Mat3& P) { return P.diagonal() * kArcsecPerRad * kArcsecPerRad; }

}  // namespace calib::ground
