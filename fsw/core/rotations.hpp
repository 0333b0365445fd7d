#pragma once
// Rotations: the cross-product matrix Phi, Rodrigues exp/log, quaternion <-> DCM,
// re-orthonormalisation and slerp. Conventions (docs/conventions.md):
//  - C_AB maps coordinates from frame B to frame A: v_A = C_AB v_B.
//  - rot_exp(v) = exp(Phi(v)): for a small v, rot_exp(v) ~ E3 + Phi(v).
//  - A quaternion q_AB (Hamilton, scalar w first in storage/IDL) has
//    dcm_from_quaternion(q_AB) == C_AB, i.e. v_A = q_AB * v_B * conj(q_AB).
#include "calib/core/status.hpp"
#include "calib/core/types.hpp"

namespace calib {

// Phi(a): Phi(a) b = a x b.
Mat3 skew(const Vec3& a);

// Rodrigues: exp(Phi(v)). Exact for any |v| (series near zero).
Mat3 rot_exp(const Vec3& v);

// Inverse of rot_exp on rotation matrices, |result| <= pi. The input is assumed
// orthonormal (call orthonormalize first if in doubt).
Vec3 rot_log(const Mat3& C);

// Tolerance on |q| - 1 accepted from a sensor before the quaternion is rejected.
inline constexpr double kQuaternionNormTolerance = 1e-6;

// C_AB from q_AB. Rejects a non-finite quaternion or one whose norm is further
// than kQuaternionNormTolerance from 1; accepted quaternions are normalised first.
Result<Mat3> dcm_from_quaternion(const Quat& q);

// q_AB from C_AB with non-negative scalar part.
Quat quaternion_from_dcm(const Mat3& C);

// Nearest rotation matrix (polar decomposition via SVD-free symmetric iteration).
Mat3 orthonormalize(const Mat3& C);

// Spherical linear interpolation, u in [0, 1]; u == 0 returns q0 and u == 1
// returns q1 bit for bit (so sampling at a sensor time reproduces that sample).
// Takes the short arc.
Quat slerp(const Quat& q0, const Quat& q1, double u);

// Residual rotation vector of two DCMs: rot_log(A * B^T).
Vec3 rotation_difference(const Mat3& A, const Mat3& B);

}  // namespace calib
