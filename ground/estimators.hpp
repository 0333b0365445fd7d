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
#include <string_view>
#include <vector>

#include "calib/core/types.hpp"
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

struct KnownMarkerEstimator {
  const char* name;
  Mat3 (*estimate)(const KnownMarkerVariant&);  // the refined C_EK
};

inline constexpr std::array kKnownMarkerEstimators{
    // The paper's LSQ of (10), linearised once at C*_EK.
    KnownMarkerEstimator{"lsq_once", [](const KnownMarkerVariant& x) { return lsq_once(x.data).C_EK; }},
    KnownMarkerEstimator{"lsq_iterated",
                         [](const KnownMarkerVariant& x) { return lsq_iterated(x.data, x.noise).C_EK; }},
    // The paper's observer (11) as its text describes it, run by the flight task.
    KnownMarkerEstimator{"paper_observer",
                         [](const KnownMarkerVariant& x) {
                           const sim::VariantData& v = x.variant;
                           const OnboardConfig c =
                               make_paper_observer_config(x.noise, v.camera_model, v.C_EK_model, x.sigma_theta_rad);
                           return replay_task(v, task_config_for(v, c)).estimate.C_EK;
                         }},
    // The flight default (docs/onboard_filter.md).
    KnownMarkerEstimator{"onboard",
                         [](const KnownMarkerVariant& x) {
                           const sim::VariantData& v = x.variant;
                           const OnboardConfig c = make_onboard_config(x.noise, v.camera_model, v.C_EK_model);
                           return replay_task(v, task_config_for(v, c)).estimate.C_EK;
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

// An iterative solver's account of one run.
struct SolverStatus {
  bool converged{false};
  bool covariance_ok{false};
  int iterations{0};
};

struct UnknownMarkerResult {
  Mat3 C_EK{Mat3::Identity()};
  std::optional<Mat3> covariance;      // the covariance it claims, when computed (estimators with a covariance row)
  std::optional<SolverStatus> solver;  // estimators that report their solver
};

struct UnknownMarkerEstimator {
  const char* name;
  UnknownMarkerResult (*estimate)(const UnknownMarkerVariant&);
  const char* covariance_row;  // row of the root of the claimed variance, averaged; nullptr: none
  bool reports_solver;         // convergence, covariance and iterations counted per tracker count
};

inline constexpr std::array kUnknownMarkerEstimators{
    // The paper's LSQ of (4), (5) at C*_EK.
    UnknownMarkerEstimator{"lsq_once",
                           [](const UnknownMarkerVariant& x) {
                             return UnknownMarkerResult{unknown_lsq_once(x.data, x.markers, x.pairing).C_EK, {}, {}};
                           },
                           nullptr, false},
    // The paper's observer of (6), (7).
    UnknownMarkerEstimator{
        "paper_observer",
        [](const UnknownMarkerVariant& x) {
          return UnknownMarkerResult{
              unknown_paper_observer(x.data, x.markers, x.noise, x.observer, x.pairing).C_EK, {}, {}};
        },
        nullptr, false},
    UnknownMarkerEstimator{"bundle_adjustment",
                           [](const UnknownMarkerVariant& x) {
                             const BundleAdjustmentResult r = bundle_adjust(x.data, x.markers, x.noise, x.ba);
                             UnknownMarkerResult e{r.C_EK, {},
                                                   SolverStatus{r.converged, r.covariance_ok, r.iterations}};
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
