#pragma once
// Fixed-size linear-algebra types of the flight core. Dynamic-size Eigen types
// allocate and are not used in fsw/.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace calib {

using Vec2 = Eigen::Matrix<double, 2, 1>;
using Vec3 = Eigen::Matrix<double, 3, 1>;
using Vec4 = Eigen::Matrix<double, 4, 1>;
using Mat3 = Eigen::Matrix<double, 3, 3>;
using Mat63 = Eigen::Matrix<double, 6, 3>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Quat = Eigen::Quaterniond;  // Hamilton convention, see docs/conventions.md

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kArcsecPerRad = 180.0 * 3600.0 / kPi;
inline constexpr double kRadPerArcsec = 1.0 / kArcsecPerRad;
inline constexpr double kRadPerArcmin = 60.0 * kRadPerArcsec;
inline constexpr double kRadPerDeg = kPi / 180.0;

}  // namespace calib
