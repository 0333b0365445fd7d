#include "calib/ground/tracking_score.hpp"

#include <fstream>
#include <map>
#include <memory>
#include <stdexcept>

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

void write_track_csv(const std::string& path, const std::vector<std::string>& names,
                     const std::vector<std::vector<TrackedTheta>>& tracks, const TruthAt& truth,
                     const std::string& comments) {
  std::ofstream csv(path);
  if (!csv) throw std::runtime_error("cannot write " + path);
  csv << comments << "method,t_s,truth1_arcsec,truth2_arcsec,truth3_arcsec,est1_arcsec,est2_arcsec,est3_arcsec,"
                     "sigma1_arcsec,sigma2_arcsec,sigma3_arcsec\n";
  csv.precision(17);  // read back bit for bit (docs/analysis.md)
  for (std::size_t m = 0; m < tracks.size(); ++m) {
    for (const TrackedTheta& e : tracks[m]) {
      const std::optional<Vec3> theta_true = truth(e);
      if (!theta_true) continue;
      const Vec3 t = *theta_true / kRadPerArcsec;
      const Vec3 x = e.theta / kRadPerArcsec;
      const Vec3 s = e.covariance.diagonal().cwiseSqrt() / kRadPerArcsec;
      csv << names[m] << "," << e.t_s << "," << t(0) << "," << t(1) << "," << t(2) << "," << x(0) << "," << x(1)
          << "," << x(2) << "," << s(0) << "," << s(1) << "," << s(2) << "\n";
    }
    csv << "\n\n";  // a gnuplot data block per method
  }
  if (!csv) throw std::runtime_error("write failed: " + path);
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
