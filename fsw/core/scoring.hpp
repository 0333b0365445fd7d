#pragma once
// The score of a calibration, the one definition every table, plot, monitor
// line and test uses (docs/conventions.md, "the residual"):
//   residual = rot_log(C_EK_true C_EK_est^T),
// the small rotation, in the tracker frame E, that takes the estimate onto the
// truth (C_EK_true = Rot(residual) C_EK_est). Its sign matches theta: an
// estimate short of the truth by d leaves residual = +d.
#include "calib/core/rotations.hpp"
#include "calib/core/types.hpp"

namespace calib {

inline Vec3 calibration_residual(const Mat3& C_EK_true, const Mat3& C_EK_est) {
  return rot_log(C_EK_true * C_EK_est.transpose());
}

inline Vec3 calibration_residual_arcsec(const Mat3& C_EK_true, const Mat3& C_EK_est) {
  return calibration_residual(C_EK_true, C_EK_est) * kArcsecPerRad;
}

// One-sigma per axis from a covariance's diagonal. A diagonal that round-off
// made slightly negative gives 0, not NaN.
inline Vec3 sigma_from_covariance(const Mat3& P) { return P.diagonal().cwiseMax(0.0).cwiseSqrt(); }

inline Vec3 sigma_arcsec(const Mat3& P) { return sigma_from_covariance(P) * kArcsecPerRad; }

}  // namespace calib
