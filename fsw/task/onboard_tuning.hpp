#pragma once
// Tuning of the onboard observer from the sensor specification (method.md
// section 9: alpha, beta, W and P-(0) "on physical grounds"). Used by calib-task,
// by the in-process replay of the ground tool and by the tests, so the three run
// the same filter. docs/onboard_filter.md explains the choices.
//
// Onboard filter: the errors shared between rows (star tracker and GPS per
// image, catalogue per marker, focal scale) are nuisance states with their
// specified sigmas; alpha is left with what is independent per row, the
// centroid reading error over the focal length. W = 0: with the noise modelled,
// inflating P only discards information.
//
// Paper observer: theta alone, alpha the variance of one row of (11) with every
// error folded in as if independent - the star tracker about its axes 1 and 2
// (axis 3 is near the line of sight and moves e by only |e x E3| eps3), GPS and
// catalogue over the slant range, the reading error over f - and the fuzzy
// inflation with W of the paper's kind.
#include <algorithm>
#include <cmath>

#include "calib/core/pair_angle.hpp"
#include "calib/core/onboard_calibrator.hpp"
#include "calib/core/types.hpp"

namespace calib {

struct SensorNoise {
  Vec3 star_tracker_sigma_rad{Vec3::Zero()};  // per exposure, after averaging the trackers
  double gps_sigma_m{0.0};                    // per axis
  double catalogue_sigma_m{0.0};              // per axis, known markers
  double image_sigma_m{0.0};                  // per focal-plane coordinate
  double focal_rel_sigma{0.0};                // f*/f - 1
};

// Threshold of the innovation gate for a false-alarm probability p per
// marker: the normalised innovation squared of a marker's two focal-plane
// residuals is chi-square with 2 degrees of freedom when the filter is
// consistent, whose upper tail is exactly exp(-x/2), so the quantile is -2 ln p.
inline double innovation_gate_for(double false_alarm_probability) { return -2.0 * std::log(false_alarm_probability); }

// The flight default (docs/onboard_filter.md "Innovation gate"): 1e-6 per
// marker, gate 27.63. A campaign of 10^5 good markers loses one with
// probability ~10 %; a 20-sigma outlier (NIS ~ 400) never passes.
inline constexpr double kFlightGateFalseAlarm = 1e-6;

// Threshold of the marker-pair angle check (TaskConfig::pair_check) for a
// false-alarm probability p per pair: the squared normalised residual
// (residual / sigma)^2 of a pair is chi-square with 1 degree of freedom, whose
// upper tail is erfc(sqrt(x / 2)); solved for x by bisection (decreasing in x).
// p = 1e-6 gives 23.93 (4.89 sigma).
inline double pair_gate_for(double false_alarm_probability) {
  double lo = 0.0;
  double hi = 1e4;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (std::erfc(std::sqrt(0.5 * mid)) > false_alarm_probability) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

// The pair check's noise: the specification's, nothing folded in (the star
// tracker does not enter the angle).
inline PairAngleNoise pair_angle_noise(const SensorNoise& n) {
  return PairAngleNoise{n.image_sigma_m, n.focal_rel_sigma, n.gps_sigma_m, n.catalogue_sigma_m};
}

struct OnboardTuning {
  double prior_sigma_rad{1.0 * kRadPerDeg};  // P-(0) = prior^2 E3: the alignment is known to ~10-20 arcmin
  int max_iterations{6};
  double gate_nis{innovation_gate_for(kFlightGateFalseAlarm)};  // 0 = no gate
};

// Variance of one row of (11) with every error folded in (paper observer).
inline double row_variance(const SensorNoise& n, const CameraModel& camera, double range_m) {
  const double st = 0.5 * (n.star_tracker_sigma_rad.x() * n.star_tracker_sigma_rad.x() +
                           n.star_tracker_sigma_rad.y() * n.star_tracker_sigma_rad.y());
  const double pos = (n.gps_sigma_m * n.gps_sigma_m + n.catalogue_sigma_m * n.catalogue_sigma_m) / (range_m * range_m);
  const double img = n.image_sigma_m * n.image_sigma_m / (camera.focal_length_m * camera.focal_length_m);
  // A floor keeps alpha > 0 for noise-free test scenarios.
  return std::max(st + pos + img, 1e-24);
}

// Variance of what is independent per row: the reading error over f.
inline double reading_variance(const SensorNoise& n, const CameraModel& camera) {
  return std::max(n.image_sigma_m * n.image_sigma_m / (camera.focal_length_m * camera.focal_length_m), 1e-24);
}

inline OnboardConfig make_onboard_config(const SensorNoise& noise, const CameraModel& camera, const Mat3& C_EK_model,
                                         const OnboardTuning& tuning = {}) {
  OnboardConfig c;
  c.camera = camera;
  c.C_EK_model = C_EK_model;
  c.P0 = Mat3::Identity() * tuning.prior_sigma_rad * tuning.prior_sigma_rad;
  const double alpha = reading_variance(noise, camera);
  c.observer = FuzzyObserverParams{alpha, alpha, Vec3::Zero()};
  c.nuisance = NuisanceModel{noise.star_tracker_sigma_rad, noise.gps_sigma_m, noise.focal_rel_sigma,
                             noise.catalogue_sigma_m};
  c.max_iterations = tuning.max_iterations;
  c.gate_nis = tuning.gate_nis;
  return c;
}
// The paper's observer as its text describes it: one linearisation per marker,
// the fuzzy inflation with W of the paper's kind (its values for eq. 7), and
// P-(0) from the expected size of theta.
inline OnboardConfig make_paper_observer_config(const SensorNoise& noise, const CameraModel& camera,
                                                const Mat3& C_EK_model, double theta_sigma_rad,
                                                double range_m = 700e3) {
  OnboardConfig c;
  c.camera = camera;
  c.C_EK_model = C_EK_model;
  c.P0 = Mat3::Identity() * theta_sigma_rad * theta_sigma_rad;
  const double alpha = row_variance(noise, camera, range_m);
  c.observer = FuzzyObserverParams{alpha, alpha, Vec3(0.001, 0.001, 0.004)};
  c.max_iterations = 1;
  return c;
}

}  // namespace calib
