#pragma once
// The tracking error of an estimate track against a moving truth: at each
// estimate, rot_log(C_true(t) C_hat(t)^T) with C = rot_exp(theta) C*_EK (the
// same error every report prints), summed per axis, and its NEES against the
// estimate's covariance. `calib-ground campaign` (truth from the scenario's
// motion), `calib-ground solve` (truth from a data set's truth_theta.csv) and
// `calib-ground monitor` (truth from the rig's calib_exposure_truth) score with it.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "calib/core/types.hpp"
#include "calib/ground/tracking_smoother.hpp"
#include "calib/sim/dataset.hpp"

namespace calib::ground {

struct TrackingStats {
  Vec3 sum_sq{Vec3::Zero()};  // rad^2
  double nees_sum{0.0};
  long n{0};
  [[nodiscard]] Vec3 rms_arcsec() const;
  [[nodiscard]] double nees() const { return n > 0 ? nees_sum / static_cast<double>(n) : 0.0; }
  void add(const Vec3& error_rad, const Mat3& covariance);
};

// The true theta at an estimate, or nothing (the estimate is not scored).
using TruthAt = std::function<std::optional<Vec3>(const TrackedTheta&)>;

// A moving truth as a data set (truth_theta.csv) or the rig (calib_exposure_truth)
// carries it, theta at each exposure: the truth at an estimate is the
// exposure's whose time is the estimate's t_s (an estimate's t_s is the
// exposure time of its last marker); nothing at any other time.
TruthAt truth_at_exposures(const std::vector<sim::ExposureTheta>& truth);

// The track CSV write_tracking_plot renders (calib/ground/plot.hpp,
// docs/analysis.md): `comments`, then per method (names[m], tracks[m]) a
// gnuplot data block of rows method, t_s, truth1..3, est1..3, sigma1..3 in
// arcsec, %.17g; estimates without a truth are left out. Throws
// std::runtime_error if the file cannot be written.
void write_track_csv(const std::string& path, const std::vector<std::string>& names,
                     const std::vector<std::vector<TrackedTheta>>& tracks, const TruthAt& truth,
                     const std::string& comments);

// Adds every estimate of `track` that has a truth to `all`, and to `late` as
// well when given and the estimate is after t_mid_s.
void add_tracking_errors(const std::vector<TrackedTheta>& track, const Mat3& C_EK_model, const TruthAt& truth,
                         TrackingStats& all, TrackingStats* late = nullptr, double t_mid_s = 0.0);

}  // namespace calib::ground
