#include "calib/sim/earth.hpp"

#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/Geodesic.hpp>
#include <cmath>

namespace calib::sim {

Vec3 earth_fixed_velocity(const Mat3& C_JI, const Vec3& R_I, const Vec3& V_I) {
  const Vec3 omega_I = kEarthRotationRate * C_JI.row(2).transpose();
  return C_JI * (V_I - omega_I.cross(R_I));
}

EarthFixedState earth_fixed_state(const EarthOrientationParams& eop, const Orbit& orbit, double t_s) {
  EarthFixedState s;
  s.t_s = t_s;
  const OrbitState o = orbit.state(t_s);
  s.R_I = o.R_I;
  s.V_I = o.V_I;
  s.C_JI = itrs_from_gcrs(eop, t_s);
  s.R_J = s.C_JI * o.R_I;
  s.V_J = earth_fixed_velocity(s.C_JI, o.R_I, o.V_I);
  return s;
}

Vec3 j2_pole(const EarthOrientationParams& eop, PoleModel model) {
  if (model == PoleModel::kGcrsZ) return Vec3::UnitZ();
  return itrs_from_gcrs(eop, 0.0).row(2).transpose();
}

Vec3 ecef_from_geodetic(const Geodetic& g) {
  Vec3 r;
  GeographicLib::Geocentric::WGS84().Forward(g.lat_deg, g.lon_deg, g.h_m, r.x(), r.y(), r.z());
  return r;
}

Geodetic geodetic_from_ecef(const Vec3& r_J) {
  Geodetic g;
  GeographicLib::Geocentric::WGS84().Reverse(r_J.x(), r_J.y(), r_J.z(), g.lat_deg, g.lon_deg, g.h_m);
  return g;
}

Mat3 enu_axes(double lat_deg, double lon_deg) {
  const double la = lat_deg * kRadPerDeg, lo = lon_deg * kRadPerDeg;
  Mat3 A;
  A.col(0) = Vec3(-std::sin(lo), std::cos(lo), 0.0);
  A.col(1) = Vec3(-std::sin(la) * std::cos(lo), -std::sin(la) * std::sin(lo), std::cos(la));
  A.col(2) = Vec3(std::cos(la) * std::cos(lo), std::cos(la) * std::sin(lo), std::sin(la));
  return A;
}

double ground_distance(const Vec3& a_J, const Vec3& b_J) {
  const Geodetic a = geodetic_from_ecef(a_J), b = geodetic_from_ecef(b_J);
  double s12 = 0.0;
  GeographicLib::Geodesic::WGS84().Inverse(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg, s12);
  return s12;
}

double off_nadir_angle(const Vec3& R_J, const Vec3& p_J) {
  const Geodetic g = geodetic_from_ecef(R_J);
  const Vec3 down = -enu_axes(g.lat_deg, g.lon_deg).col(2);
  const Vec3 los = (p_J - R_J).normalized();
  return std::atan2(los.cross(down).norm(), los.dot(down));
}

}  // namespace calib::sim
