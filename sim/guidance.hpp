#pragma once
// Attitude guidance of an imaging pass: the TRUE camera frame K is pointed, not
// the model one. Its -z axis (the scene is at -z) goes from the spacecraft to an
// aim point; at zero yaw its x axis is the Earth-fixed velocity projected
// perpendicular to that axis, and yaw is a right-handed rotation about +z_K
// (near nadir +z_K is roughly zenith, so positive yaw turns x to the left of
// the track). Pointing the true frame keeps the markers on the detector
// whatever theta is: aiming through the model C*_EK would move them by
// |theta| * range (12 km for 1 deg at 700 km), off a 0.1 m / 6 m detector.
//
// Between exposures the aim point and the yaw are linear in time from one
// exposure's values to the next (held before the first and after the last), so
// the attitude is continuous, and at an exposure time it is exactly that
// exposure's attitude.
#include <vector>

#include "calib/core/types.hpp"

namespace calib::sim {

// C_JK for a spacecraft at R_J moving at V_J (frame J), aimed at aim_J.
// Throws std::invalid_argument if V_J is parallel to the line of sight.
Mat3 camera_attitude(const Vec3& R_J, const Vec3& V_J, const Vec3& aim_J, double yaw_rad);

class PointingSchedule {
 public:
  PointingSchedule(std::vector<double> t_s, std::vector<Vec3> aim_J, std::vector<double> yaw_rad);

  struct Command {
    Vec3 aim_J;
    double yaw_rad;
  };
  [[nodiscard]] Command at(double t_s) const;

 private:
  std::vector<double> t_;
  std::vector<Vec3> aim_;
  std::vector<double> yaw_;
};

}  // namespace calib::sim
