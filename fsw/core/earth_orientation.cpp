#include "calib/core/earth_orientation.hpp"

#include <erfa.h>

namespace calib {

Mat3 itrs_from_gcrs(const EarthOrientationParams& eop, double t_s) {
  constexpr double kSecPerDay = 86400.0;
  const double utc2 = t_s / kSecPerDay;
  const double tt2 = utc2 + (eop.tai_minus_utc_s + 32.184) / kSecPerDay;
  const double ut12 = utc2 + eop.ut1_minus_utc_s / kSecPerDay;
  double r[3][3];
  eraC2t06a(eop.epoch_jd_utc, tt2, eop.epoch_jd_utc, ut12, eop.xp_rad, eop.yp_rad, r);
  Mat3 C;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) C(i, j) = r[i][j];
  }
  return C;
}

Vec3 predict_earth_fixed_position(const Vec3& R_J, const Vec3& V_J, double dt_s) {
  const Vec3 omega(0.0, 0.0, kEarthRotationRate);
  const double r = R_J.norm();
  const Vec3 a = -kEarthMu / (r * r * r) * R_J - 2.0 * omega.cross(V_J) - omega.cross(omega.cross(R_J));
  return R_J + dt_s * V_J + 0.5 * dt_s * dt_s * a;
}

}  // namespace calib
