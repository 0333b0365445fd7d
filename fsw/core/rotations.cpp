#include "calib/core/rotations.hpp"

#include <algorithm>
#include <cmath>

namespace calib {

Mat3 skew(const Vec3& a) {
  Mat3 m;
  m << 0.0, -a.z(), a.y(),
       a.z(), 0.0, -a.x(),
       -a.y(), a.x(), 0.0;
  return m;
}

Mat3 rot_exp(const Vec3& v) {
  const double th2 = v.squaredNorm();
  const double th = std::sqrt(th2);
  double a;  // sin(th)/th
  double b;  // (1 - cos(th))/th^2
  if (th < 1e-4) {
    // Taylor series; the truncation error is below 1e-20 for th < 1e-4.
    a = 1.0 - th2 / 6.0 + th2 * th2 / 120.0;
    b = 0.5 - th2 / 24.0 + th2 * th2 / 720.0;
  } else {
    a = std::sin(th) / th;
    b = (1.0 - std::cos(th)) / th2;
  }
  const Mat3 K = skew(v);
  return Mat3::Identity() + a * K + b * K * K;
}

Vec3 rot_log(const Mat3& C) {
  // C = cos(th) E3 + sin(th) Phi(n) + (1 - cos(th)) n n^T. The antisymmetric part
  // gives w = 2 sin(th) n, the trace gives cos(th); atan2 keeps th accurate near 0
  // and near pi, where acos alone loses half the digits.
  const double c = 0.5 * (C.trace() - 1.0);
  const Vec3 w(C(2, 1) - C(1, 2), C(0, 2) - C(2, 0), C(1, 0) - C(0, 1));
  const double s = 0.5 * w.norm();
  const double th = std::atan2(s, c);
  if (th < 1e-4) {
    return 0.5 * (1.0 + th * th / 6.0) * w;  // th / (2 sin th) by its series
  }
  if (c >= 0.0) {
    return (th / s) * 0.5 * w;
  }
  // Beyond pi/2 the axis comes from the symmetric part, n n^T = (sym(C) - c E3)/(1 - c),
  // which stays well conditioned up to pi; w only fixes the sign.
  const Mat3 nn = (0.5 * (C + C.transpose()) - c * Mat3::Identity()) / (1.0 - c);
  int k = 0;
  nn.diagonal().maxCoeff(&k);
  Vec3 n = nn.col(k) / std::sqrt(nn(k, k));
  if (n.dot(w) < 0.0) n = -n;
  return th * n.normalized();
}

Result<Mat3> dcm_from_quaternion(const Quat& q) {
  const Vec4 c = q.coeffs();
  if (!c.allFinite()) return Result<Mat3>::failure(Status::kNonFinite);
  const double n = c.norm();
  if (std::abs(n - 1.0) > kQuaternionNormTolerance) {
    return Result<Mat3>::failure(Status::kNonUnitQuaternion);
  }
  return Result<Mat3>::success(Quat(c / n).toRotationMatrix());
}

Quat quaternion_from_dcm(const Mat3& C) {
  Quat q(C);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  return q;
}

Mat3 orthonormalize(const Mat3& C) {
  // Newton iteration for the orthogonal polar factor, X <- (X + X^-T)/2; it
  // converges quadratically from any near-orthonormal start. A fixed count keeps
  // the cost bounded; three steps take 1e-6 drift to rounding level.
  Mat3 X = C;
  for (int i = 0; i < 4; ++i) {
    X = 0.5 * (X + X.inverse().transpose());
  }
  return X;
}

Quat slerp(const Quat& q0, const Quat& q1, double u) {
  if (u <= 0.0) return q0;
  if (u >= 1.0) return q1;
  double d = q0.coeffs().dot(q1.coeffs());
  Vec4 c1 = q1.coeffs();
  if (d < 0.0) {  // short arc
    d = -d;
    c1 = -c1;
  }
  Vec4 out;
  if (d > 1.0 - 1e-12) {
    out = (1.0 - u) * q0.coeffs() + u * c1;
  } else {
    const double om = std::acos(d);
    const double so = std::sin(om);
    out = (std::sin((1.0 - u) * om) / so) * q0.coeffs() + (std::sin(u * om) / so) * c1;
  }
  Quat q;
  q.coeffs() = out.normalized();
  return q;
}

Vec3 rotation_difference(const Mat3& A, const Mat3& B) { return rot_log(A * B.transpose()); }

}  // namespace calib
