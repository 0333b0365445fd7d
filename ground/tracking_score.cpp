#include "calib/ground/tracking_score.hpp"

#include <map>
#include <memory>

#include <Eigen/Cholesky>

#include "calib/core/rotations.hpp"

namespace calib::ground {

Vec3 TrackingStats::rms_arcsec() const {
  if (n == 0) return Vec3::Zero();
  return (sum_sq / static_cast<double>(n)).cwiseSqrt() / kRadPerArcsec;
}

void TrackingStats::add(const Vec3& error_rad, const Mat3& covariance) {
  sum_sq += error_rad.cwiseAbs2();
  nees_sum += error_rad.dot(covariance.ldlt().solve(error_rad));
  ++n;
}

TruthAt truth_at_exposures(const std::vector<sim::ExposureTheta>& truth) {
  auto by_time = std::make_shared<std::map<double, Vec3>>();
  for (const sim::ExposureTheta& e : truth) by_time->emplace(e.t_s, e.theta);
  return [by_time](const TrackedTheta& e) -> std::optional<Vec3> {
    const auto it = by_time->find(e.t_s);
    if (it == by_time->end()) return std::nullopt;
    return it->second;
  };
}

void add_tracking_errors(const std::vector<TrackedTheta>& track, const Mat3& C_EK_model, const TruthAt& truth,
                         TrackingStats& all, TrackingStats* late, double t_mid_s) {
  for (const TrackedTheta& e : track) {
    const std::optional<Vec3> theta_true = truth(e);
    if (!theta_true) continue;
    const Mat3 C_true = rot_exp(*theta_true) * C_EK_model;
    const Mat3 C_hat = rot_exp(e.theta) * C_EK_model;
    const Vec3 err = rotation_difference(C_true, C_hat);  // rot_log(C_true C_hat^T), as every report
    all.add(err, e.covariance);
    if (late != nullptr && t_mid_s < e.t_s) late->add(err, e.covariance);
  }
}

}  // namespace calib::ground
