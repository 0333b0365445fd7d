#pragma once
// The onboard known-marker update (method.md section 3, "the onboard scenario",
// and section 9): one call per marker observation. It forms eq. (11) at the
// current C_EK, processes its three scalar rows with the observer (9), and
// applies the correction as an exact rotation, C_EK <- Rot(dtheta) C_EK.
//
// The one marker's update may be iterated (an iterated-EKF step): relinearise at
// the provisional estimate and re-process the same rows from the same prior
// until the relinearisation point stops moving. That is what makes the filter
// insensitive to 1-deg initial errors (Table 5) without storing any history.
//
// Sensor errors shared between rows are carried as nuisance states instead of
// being folded into alpha (docs/onboard_filter.md): the star tracker's and
// GPS's errors of the current image (common to every marker of that image,
// renewed at each new image), the focal-length scale error (common to all), and
// the catalogue error of each marker in view (common to all images of that
// marker, kept in a fixed number of slots); their columns and signs are
// known_marker_sensitivities() (measurement.hpp). With their sigmas zero the filter is
// the paper's three-state observer; with them set it is the sequential form of
// the fully weighted batch solution, and P is the covariance it claims.
//
// The observer's theta is the error rotation of the current C_EK (reset to zero
// after every applied correction); its covariance is also the covariance of
// theta_hat to first order.
#include <array>
#include <cstdint>

#include "calib/core/camera.hpp"
#include "calib/core/fuzzy_observer.hpp"
#include "calib/core/rotations.hpp"
#include "calib/core/status.hpp"
#include "calib/core/time_model.hpp"
#include "calib/core/types.hpp"

namespace calib {

// Catalogue-error slots: markers whose catalogue error is tracked at once.
inline constexpr int kMaxMarkerSlots = 16;
// State layout: tracker(3), GPS(3), theta(3), focal scale(1), markers(3 each).
// The per-image states lead so that renewing them at each image is O(N).
// With the motion states on (docs/tracking.md section 2: rate, cos 1, sin 1,
// cos 2, sin 2 of the time model, 3 axes each) they take the last
// kMotionStates indices, the place of the last five marker slots: the
// capacity (and so the cost and the layout with them off) stays that of the
// constant filter, and 11 slots remain for the markers in view.
inline constexpr int kTrackerIndex = 0;
inline constexpr int kGpsIndex = 3;
inline constexpr int kThetaIndex = 6;
inline constexpr int kFocalIndex = 9;
inline constexpr int kMarkerIndex = 10;
inline constexpr int kOnboardStates = kMarkerIndex + 3 * kMaxMarkerSlots;
inline constexpr int kMotionTerms = kTimeModelTerms - 1;  // the time model's terms after the constant
inline constexpr int kMotionStates = 3 * kMotionTerms;
inline constexpr int kMotionIndex = kOnboardStates - kMotionStates;
inline constexpr int kMarkerSlotsWithMotion = (kMotionIndex - kMarkerIndex) / 3;
static_assert((kMotionIndex - kMarkerIndex) % 3 == 0, "the motion states replace whole marker slots");
inline constexpr int kMaxMotionHarmonics = 2;

using MotionStates = Eigen::Matrix<double, kMotionStates, 1>;
using MotionJacobian = Eigen::Matrix<double, 3, kMotionStates>;
using OnboardSelector = Eigen::Matrix<double, 3, kOnboardStates>;

// The onboard model of a moving theta (docs/tracking.md section 2): the
// current misalignment is theta(t) = theta0 + J(t) m, theta0 the observer's
// theta (folded into C_EK after every marker), m the motion states, J(t) the
// shared time model's columns after the constant (time_model.hpp). A term
// whose prior sigma is zero is switched off (zero variance, never moved);
// all sigmas zero = no motion states, the constant (or random-walk) filter.
struct MotionModel {
  double period_s{0.0};              // of the harmonics (the orbital period), > 0 when any term is on
  double t_ref_s{0.0};               // origin of the rate and the phases, s of the task's clock
  int harmonics{0};                  // harmonics carried, 0..kMaxMotionHarmonics
  double harmonic_sigma_rad{0.0};    // prior sigma of each cosine and sine coefficient, per axis
  double rate_sigma_rad_per_s{0.0};  // prior sigma of the rate, per axis; 0 = no rate state
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.period_s, s.t_ref_s, s.harmonics, s.harmonic_sigma_rad, s.rate_sigma_rad_per_s);
  }

  [[nodiscard]] bool on() const { return (harmonics > 0 && harmonic_sigma_rad > 0.0) || rate_sigma_rad_per_s > 0.0; }
  [[nodiscard]] Status validate() const;
  // Prior variances of the 15 motion states (zero for the terms switched off).
  [[nodiscard]] MotionStates prior_variance() const;
};

// d theta(t) / d m: the columns of time_model_jacobian() after the constant.
inline MotionJacobian motion_jacobian(const MotionModel& m, double t_s) {
  return time_model_jacobian(TimeModel{m.period_s, m.t_ref_s}, t_s).rightCols<kMotionStates>();
}

// The rows of (11) on the motion states, from the rows B^T H on theta: a
// perturbation dm moves theta(t) by J dm, so its rows are (B^T H) J.
template <int R>
Eigen::Matrix<double, R, kMotionStates> motion_rows(const Eigen::Matrix<double, R, 3>& BtH, const MotionJacobian& J) {
  return BtH * J;
}

// The published C_EK(t): the motion at t applied to the constant part, rot_exp(J m) C_EK0.
inline Mat3 motion_C_EK(const Mat3& C_EK0, const MotionJacobian& J, const MotionStates& m) {
  return rot_exp(J * m) * C_EK0;
}

// d (error rotation of the published C_EK(t)) / d (observer state): identity
// on theta, J(t) on the motion states, zero elsewhere. Its P projection is
// the covariance of theta(t), A P A^T.
inline OnboardSelector theta_at_selector(const MotionJacobian& J) {
  OnboardSelector A = OnboardSelector::Zero();
  A.middleCols<3>(kThetaIndex) = Mat3::Identity();
  A.middleCols<kMotionStates>(kMotionIndex) = J;
  return A;
}

// Prior sigmas of the nuisance states; zero switches a nuisance off.
struct NuisanceModel {
  Vec3 star_tracker_sigma_rad{Vec3::Zero()};  // per image, about E axes (after averaging trackers)
  double gps_sigma_m{0.0};                    // per image, per axis
  double focal_rel_sigma{0.0};                // f*/f - 1
  double catalogue_sigma_m{0.0};              // per marker, per axis
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.star_tracker_sigma_rad, s.gps_sigma_m, s.focal_rel_sigma, s.catalogue_sigma_m);
  }

  [[nodiscard]] Status validate() const;
  [[nodiscard]] bool any() const;
};

struct OnboardConfig {
  CameraModel camera{};                     // model camera, f*
  Mat3 C_EK_model{Mat3::Identity()};        // C*_EK, the pre-calibration model
  Mat3 P0{Mat3::Identity() * 1e-4};         // P-(0) of theta, rad^2
  FuzzyObserverParams observer{};           // alpha (rad^2 per row, errors not in `nuisance`), beta, W
  NuisanceModel nuisance{};
  int max_iterations{6};                    // iterations of one marker's update, >= 1
  double iteration_tolerance_rad{1e-11};    // stop when the relinearisation point moves less
  double gate_nis{0.0};                     // reject if the normalised innovation squared (2 dof) exceeds this; 0 = off
  // Random walk of theta (docs/tracking.md): variance added per second of
  // exposure time between two markers, per axis, rad^2/s. Zero = theta is
  // constant, the paper's model (no time update at all).
  Vec3 theta_random_walk{Vec3::Zero()};
  MotionModel motion{};                     // harmonic (and rate) states; off by default
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.camera, s.C_EK_model, s.P0, s.observer, s.nuisance, s.max_iterations, s.iteration_tolerance_rad, s.gate_nis,
       s.theta_random_walk, s.motion);
  }

  [[nodiscard]] Status validate() const;
};

// One marker seen in one image, with the sensor data interpolated to its exposure.
struct MarkerObservation {
  Mat3 C_JE{Mat3::Identity()};  // star tracker attitude in the Earth-fixed frame at the exposure
  Vec3 R_J{Vec3::Zero()};       // spacecraft position (GPS), m
  Vec3 r_J{Vec3::Zero()};       // catalogue position of the marker, m
  double x_m{0.0};              // focal-plane centroid
  double y_m{0.0};
  std::uint32_t image_id{0};   // a new id renews the per-image nuisances
  std::uint32_t marker_id{0};  // keys the marker's catalogue-error slot
  double t_s{0.0};             // exposure time, s: drives the time update of a moving theta
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp): the
  // task's recovery log holds observations.
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.C_JE, s.R_J, s.r_J, s.x_m, s.y_m, s.image_id, s.marker_id, s.t_s);
  }
};

struct OnboardCounters {
  std::uint32_t accepted{0};
  std::uint32_t rejected_total{0};
  std::uint32_t rejected[kStatusCount]{};   // by Status
  std::uint32_t last_iterations{0};         // iterations used by the last accepted update
  std::uint32_t unconverged{0};             // accepted updates that hit max_iterations
  std::uint32_t marker_slots_recycled{0};   // catalogue-error slots taken from another marker
  std::uint32_t rebuilds{0};                // rebuild() calls that succeeded (the task's recovery)
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.accepted, s.rejected_total, s.rejected, s.last_iterations, s.unconverged, s.marker_slots_recycled,
       s.rebuilds);
  }
};

class OnboardCalibrator {
 public:
  using Observer = FuzzyObserverN<kOnboardStates, kThetaIndex>;

  // Validates the configuration and resets the estimate to C*_EK.
  Status init(const OnboardConfig& config);

  // Processes one marker observation. On any error the estimate, P and the
  // observer are unchanged and the rejection is counted.
  Status update(const MarkerObservation& obs);

  // The task's recovery (fsw/task/README.md "Recovery from a run of gated
  // markers"). rebuild: back to the state init() gave, then every obs[i]
  // applied in order as update() would, but without the innovation gate and
  // without counting them (the counters count the live calls of update(); only
  // `rebuilds` grows). The same observations in the same order give the same
  // state bit for bit: update() is deterministic, and a refused update changes
  // nothing. On an error the calibrator is left at the prefix that succeeded
  // (the task then rebuilds again from a set that did succeed before).
  Status rebuild(const MarkerObservation* const* obs, int n);
  // The normalised innovation squared (2 dof) of obs against the current
  // estimate, exactly the quantity the innovation gate compares with gate_nis;
  // nothing changes.
  Status innovation_nis(const MarkerObservation& obs, double& nis);

  // The published estimate, at the exposure of the last accepted marker: with
  // motion states, C_EK(t) = rot_exp(J(t) m) C_EK0 and the covariance of
  // theta(t), A P A^T (theta_at_selector); without, C_EK0 and theta's block.
  [[nodiscard]] Vec3 theta_hat() const;          // rot_log(C_EK C*_EK^T), rad
  [[nodiscard]] Mat3 C_EK() const;
  [[nodiscard]] Mat3 covariance() const;
  [[nodiscard]] const Mat3& C_EK0() const { return C_EK_; }  // the constant part (theta0)
  [[nodiscard]] MotionStates motion() const { return observer_.state().segment<kMotionStates>(kMotionIndex); }
  [[nodiscard]] const Observer& observer() const { return observer_; }
  [[nodiscard]] const OnboardCounters& counters() const { return counters_; }
  [[nodiscard]] const OnboardConfig& config() const { return config_; }
  [[nodiscard]] bool initialised() const { return initialised_; }

  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.config_, s.C_EK_, s.observer_, s.counters_, s.image_id_, s.have_image_, s.use_clock_, s.slot_marker_,
       s.slot_last_use_, s.last_t_s_, s.have_time_, s.initialised_);
  }

 private:
  // What one update changes, built on copies: committed only on success.
  struct Draft {
    Observer prior;  // the observer with this observation's nuisance blocks renewed
    std::array<std::uint32_t, kMaxMarkerSlots> slot_marker{};
    std::array<std::uint32_t, kMaxMarkerSlots> slot_last_use{};
    std::uint32_t use_clock{0};
    int slot{-1};           // the marker's catalogue-error slot, -1 = none
    bool recycled{false};   // the slot was taken from another marker
    MotionJacobian J{MotionJacobian::Zero()};  // J(t) at the exposure (motion states on)
    bool gate{true};        // apply the innovation gate (off in a rebuild)
  };
  // Outcome of the iterated update of one marker.
  struct Passes {
    Vec3 delta{Vec3::Zero()};  // the correction of C_EK_ (theta0)
    std::uint32_t iterations{0};
    bool converged{false};
  };

  Status reject(Status s);
  Status prepare(const MarkerObservation& obs, Vec3& e_K, Draft& d) const;
  Status apply(const MarkerObservation& obs, bool live);
  Status time_update(const MarkerObservation& obs, Observer& prior) const;
  Status renew_nuisances(const MarkerObservation& obs, Draft& d) const;
  Status take_marker_slot(std::uint32_t marker_id, Draft& d) const;
  [[nodiscard]] int marker_slots() const { return config_.motion.on() ? kMarkerSlotsWithMotion : kMaxMarkerSlots; }
  Status iterate(const MarkerObservation& obs, const Vec3& e_K, const Draft& d, Observer& trial,
                 Passes& out) const;
  Status pass(const MarkerObservation& obs, const Vec3& e_K, const Draft& d, const Vec3& delta, bool first,
              Observer& trial) const;
  [[nodiscard]] Vec3 linearisation_point(const Draft& d) const;
  void commit(const MarkerObservation& obs, const Draft& d, Observer& trial, const Passes& p, bool live);

  OnboardConfig config_{};
  Mat3 C_EK_{Mat3::Identity()};
  Observer observer_{};
  OnboardCounters counters_{};
  std::uint32_t image_id_{0};
  bool have_image_{false};
  std::uint32_t use_clock_{0};
  std::array<std::uint32_t, kMaxMarkerSlots> slot_marker_{};
  std::array<std::uint32_t, kMaxMarkerSlots> slot_last_use_{};  // 0 = free
  double last_t_s_{0.0};   // exposure time of the last accepted marker (time update)
  bool have_time_{false};
  bool initialised_{false};
  // Working copies of one update (not state: update() overwrites them first).
  Draft scratch_draft_{};
  Observer scratch_trial_{};
};

}  // namespace calib
