#pragma once
// The time model of a moving misalignment (docs/tracking.md):
//   theta(t) = c0 + c1 (t - t_ref) + c2 cos(w t') + c3 sin(w t') + c4 cos(2 w t') + c5 sin(2 w t'),
// t' = t - t_ref, w = 2 pi / period (the orbital period: the thermal cycle of
// the mounts), each c_k a 3-vector about the tracker axes E. Linear in the 18
// coefficients: theta(t) = J(t) c with J(t) = [b_0(t) I3, ..., b_5(t) I3].
// The simulator's truth (sim/motion.hpp) and the ground fit of a campaign
// (ground/time_model_fit.hpp) both evaluate it here, so there is one formula.
// An amplitude A and phase phi, A cos(k w t' + phi), are c = A cos(phi) on the
// cosine and -A sin(phi) on the sine (harmonic_coefficients below).
// Header only, fixed size: usable by flight code.
#include <cmath>

#include "calib/core/types.hpp"

namespace calib {

inline constexpr int kTimeModelTerms = 6;                       // constant, rate, cos, sin, cos 2, sin 2
inline constexpr int kTimeModelCoefficients = 3 * kTimeModelTerms;
using TimeModelCoefficients = Eigen::Matrix<double, kTimeModelCoefficients, 1>;
using TimeModelJacobian = Eigen::Matrix<double, 3, kTimeModelCoefficients>;

struct TimeModel {
  double period_s{5880.0};  // of the harmonics, > 0
  double t_ref_s{0.0};      // origin of the rate and of the phases
};

// The weights b_k(t) of the six terms.
inline Eigen::Matrix<double, kTimeModelTerms, 1> time_model_weights(const TimeModel& m, double t_s) {
  const double tp = t_s - m.t_ref_s;
  const double wt = 2.0 * 3.14159265358979323846 * tp / m.period_s;
  Eigen::Matrix<double, kTimeModelTerms, 1> b;
  b << 1.0, tp, std::cos(wt), std::sin(wt), std::cos(2.0 * wt), std::sin(2.0 * wt);
  return b;
}

// d theta(t) / d c.
inline TimeModelJacobian time_model_jacobian(const TimeModel& m, double t_s) {
  const Eigen::Matrix<double, kTimeModelTerms, 1> b = time_model_weights(m, t_s);
  TimeModelJacobian J;
  for (int k = 0; k < kTimeModelTerms; ++k) J.block<3, 3>(0, 3 * k) = b(k) * Mat3::Identity();
  return J;
}

inline Vec3 time_model_theta(const TimeModel& m, const TimeModelCoefficients& c, double t_s) {
  const Eigen::Matrix<double, kTimeModelTerms, 1> b = time_model_weights(m, t_s);
  Vec3 theta = Vec3::Zero();
  for (int k = 0; k < kTimeModelTerms; ++k) theta += b(k) * c.segment<3>(3 * k);
  return theta;
}

// Coefficients of A cos(k w t' + phi) per axis on the cosine and sine of harmonic k.
inline void harmonic_coefficients(const Vec3& amplitude, const Vec3& phase_rad, Vec3& cos_coeff, Vec3& sin_coeff) {
  cos_coeff = amplitude.cwiseProduct(phase_rad.array().cos().matrix());
  sin_coeff = -amplitude.cwiseProduct(phase_rad.array().sin().matrix());
}

}  // namespace calib
