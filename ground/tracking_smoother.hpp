#pragma once
// The ground estimate of a moving misalignment over a campaign (docs/tracking.md):
// a Kalman filter and Rauch-Tung-Striebel smoother, dense (Eigen), over
//   x = [c (18 time-model coefficients, calib/core/time_model.hpp), b (3, random walk),
//        f (focal scale), the catalogue errors of the markers in view (3 per slot)]
// with theta(t_i) = J(t_i) c + b_i, c and f constant, b a random walk of
// intensity q (rad^2/s). Each image contributes its sightings' rows (the rows
// of calib-ground's weighted batch, known_marker_lsq.hpp) with its tracker and
// GPS errors folded into that image's row covariance (they are its own). The
// catalogue errors are states, common to every image of a marker (about the
// boresight they matter: 0.6 m over the 7 km between two markers is 17 arcsec
// of roll): a marker takes a slot when first seen, the least recently seen
// marker's slot is renewed (a reset in the prediction, F = 0 on that block),
// with twice as many slots as the most markers one image sees. A marker seen
// again after losing its slot counts as a new one (never in a campaign, where
// each pass has its own grid). The rows are relinearised at the previous
// pass's smoothed theta(t_i) (Gauss-Newton).
//
// Two uses, one implementation:
//  - q = 0: the batch fit of the time model to the campaign (constant + rate
//    + two harmonics of the orbit, with sigmas): the thermal signature the
//    ground tool reports (calib-ground campaign, "fit").
//  - q = the truth's: the fixed-interval smoother at the true model, the floor
//    the onboard filters are measured against.
#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "calib/core/time_model.hpp"
#include "calib/core/types.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/sim/sensor_noise.hpp"

namespace calib::ground {

// The leading states (time model, walk, focal scale); the marker slots follow.
inline constexpr int kSmootherStates = kTimeModelCoefficients + 3 + 1;
using SmootherVec = Eigen::Matrix<double, kSmootherStates, 1>;

struct TrackingModel {
  TimeModel time{};
  Vec3 random_walk_rad2_per_s{Vec3::Zero()};
  SensorNoise noise{};
  double theta0_prior_rad{1.0 * kRadPerDeg};    // sigma of c0
  double motion_prior_rad{600.0 * kRadPerArcsec};  // sigma of each harmonic coefficient, and of the rate times the span
  // Terms of the time model estimated (constant, rate, cos, sin, cos 2, sin 2);
  // a term left out has a zero prior: the smoother "at the true model" uses
  // the truth's terms only, the ground fit all of them.
  std::array<bool, kTimeModelTerms> terms{true, true, true, true, true, true};
  int iterations{3};                            // relinearisations, >= 1
};

struct TrackedTheta {
  double t_s{0.0};
  std::uint32_t image_id{0};
  Vec3 theta{Vec3::Zero()};       // rot_log(C_EK(t) C*_EK^T) estimate, rad
  Mat3 covariance{Mat3::Zero()};
};

struct TrackingFit {
  std::vector<TrackedTheta> filtered;  // causal (Kalman filter), per image
  std::vector<TrackedTheta> smoothed;  // RTS, per image
  TimeModelCoefficients coefficients{TimeModelCoefficients::Zero()};  // smoothed, with every image
  Eigen::Matrix<double, kTimeModelCoefficients, kTimeModelCoefficients> coefficient_covariance{
      Eigen::Matrix<double, kTimeModelCoefficients, kTimeModelCoefficients>::Zero()};
};

// d must have at least one image with catalogued sightings. Throws std::runtime_error otherwise.
TrackingFit smooth_campaign(const CalibrationData& d, const TrackingModel& m);

// The rows of the leading states for an image at t: d theta(t) / d x = [J(t), I3, 0].
Eigen::Matrix<double, 3, kSmootherStates> theta_selector(const TimeModel& m, double t_s);

}  // namespace calib::ground
