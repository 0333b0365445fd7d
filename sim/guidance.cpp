#include "calib/sim/guidance.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace calib::sim {

Mat3 camera_attitude(const Vec3& R_J, const Vec3& V_J, const Vec3& aim_J, double yaw_rad) {
  const Vec3 boresight = (aim_J - R_J).normalized();
  const Vec3 z = -boresight;
  const Vec3 v_perp = V_J - V_J.dot(z) * z;
  if (v_perp.norm() < 1e-6 * V_J.norm() || !v_perp.allFinite()) {
    throw std::invalid_argument("camera_attitude: velocity along the line of sight");
  }
  const Vec3 x_ref = v_perp.normalized();
  const Vec3 y_ref = z.cross(x_ref);
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  Mat3 C_JK;
  C_JK.col(0) = c * x_ref + s * y_ref;
  C_JK.col(1) = -s * x_ref + c * y_ref;
  C_JK.col(2) = z;
  return C_JK;
}

PointingSchedule::PointingSchedule(std::vector<double> t_s, std::vector<Vec3> aim_J,
                                   std::vector<double> yaw_rad)
    : t_(std::move(t_s)), aim_(std::move(aim_J)), yaw_(std::move(yaw_rad)) {
  if (t_.empty() || aim_.size() != t_.size() || yaw_.size() != t_.size() ||
      !std::is_sorted(t_.begin(), t_.end())) {
    throw std::invalid_argument("PointingSchedule: need matching, time-sorted nodes");
  }
}

PointingSchedule::Command PointingSchedule::at(double t_s) const {
  if (t_s <= t_.front()) return {aim_.front(), yaw_.front()};
  if (t_s >= t_.back()) return {aim_.back(), yaw_.back()};
  const auto hi = static_cast<std::size_t>(std::upper_bound(t_.begin(), t_.end(), t_s) - t_.begin());
  const std::size_t lo = hi - 1;
  // u == 0 exactly at a node, which then comes back bit for bit.
  const double u = (t_s - t_[lo]) / (t_[hi] - t_[lo]);
  return {aim_[lo] + u * (aim_[hi] - aim_[lo]), yaw_[lo] + u * (yaw_[hi] - yaw_[lo])};
}

}  // namespace calib::sim
