#include "calib/core/earth_orientation.hpp"

#include <erfa.h>

#include <cmath>

namespace calib {

namespace {
constexpr double kSecPerDay = 86400.0;

// The two-part dates ERFA takes: the epoch's JD and the day fraction since it.
double tt_fraction(const EarthOrientationParams& eop, double t_s) {
  return t_s / kSecPerDay + (eop.tai_minus_utc_s + 32.184) / kSecPerDay;
}
double ut1_fraction(const EarthOrientationParams& eop, double t_s) {
  return t_s / kSecPerDay + eop.ut1_minus_utc_s / kSecPerDay;
}

Mat3 from_erfa(const double r[3][3]) {
  Mat3 C;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) C(i, j) = r[i][j];
  }
  return C;
}
}  // namespace

Mat3 celestial_to_intermediate(const EarthOrientationParams& eop, double t_s) {
  double q[3][3];
  eraC2i06a(eop.epoch_jd_utc, tt_fraction(eop, t_s), q);
  return from_erfa(q);
}

// The steps of eraC2t06a after its eraC2i06a, in its order.
Mat3 itrs_from_gcrs(const EarthOrientationParams& eop, double t_s, const Mat3& Q) {
  double q[3][3];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) q[i][j] = Q(i, j);
  }
  const double era = eraEra00(eop.epoch_jd_utc, ut1_fraction(eop, t_s));
  const double sp = eraSp00(eop.epoch_jd_utc, tt_fraction(eop, t_s));
  double rpom[3][3];
  eraPom00(eop.xp_rad, eop.yp_rad, sp, rpom);
  double r[3][3];
  eraC2tcio(q, era, rpom, r);
  return from_erfa(r);
}

Mat3 itrs_from_gcrs(const EarthOrientationParams& eop, double t_s) {
  return itrs_from_gcrs(eop, t_s, celestial_to_intermediate(eop, t_s));
}

double precession_nutation_grid_time(double t_s, double step_s) {
  return step_s > 0.0 ? std::floor(t_s / step_s) * step_s : t_s;
}

Vec3 predict_earth_fixed_position(const Vec3& R_J, const Vec3& V_J, double dt_s) {
  const Vec3 omega(0.0, 0.0, kEarthRotationRate);
  const double r = R_J.norm();
  const Vec3 a = -kEarthMu / (r * r * r) * R_J - 2.0 * omega.cross(V_J) - omega.cross(omega.cross(R_J));
  return R_J + dt_s * V_J + 0.5 * dt_s * dt_s * a;
}

}  // namespace calib
