#pragma once
// Earth-fixed (ITRS, frame J) spacecraft state and the WGS-84 geodesy the
// simulator needs. C_JI is the core's itrs_from_gcrs (one Earth model in the tree).
//
// Velocity: V_J = C_JI (V_I - omega x R_I) with omega = kEarthRotationRate * pole_I
// and pole_I = C_JI^T z_J, the pole at that instant. This ignores the rate of
// precession-nutation and polar motion (~1e-11 rad/s, i.e. < 0.1 mm/s at 7000 km)
// and length-of-day variations (~1e-12 relative): both far below GPS velocity noise.
#include "calib/core/earth_orientation.hpp"
#include "calib/core/types.hpp"
#include "calib/sim/config.hpp"
#include "calib/sim/orbit.hpp"

namespace calib::sim {

// Spacecraft state at one instant in both frames.
struct EarthFixedState {
  double t_s{0.0};
  Mat3 C_JI{Mat3::Identity()};
  Vec3 R_I{Vec3::Zero()}, V_I{Vec3::Zero()};
  Vec3 R_J{Vec3::Zero()}, V_J{Vec3::Zero()};
};

Vec3 earth_fixed_velocity(const Mat3& C_JI, const Vec3& R_I, const Vec3& V_I);

EarthFixedState earth_fixed_state(const EarthOrientationParams& eop, const Orbit& orbit, double t_s);

// Earth's spin axis in GCRS for J2, per the scenario's pole model.
Vec3 j2_pole(const EarthOrientationParams& eop, PoleModel model);

struct Geodetic {
  double lat_deg{0.0};
  double lon_deg{0.0};
  double h_m{0.0};
};

Vec3 ecef_from_geodetic(const Geodetic& g);
Geodetic geodetic_from_ecef(const Vec3& r_J);

// Local east, north, up unit vectors (in J) at a geodetic position.
Mat3 enu_axes(double lat_deg, double lon_deg);

// Geodesic distance on the ellipsoid between the feet of two points, m.
double ground_distance(const Vec3& a_J, const Vec3& b_J);

// Angle between the line of sight from R_J to p_J and the geodetic nadir at R_J.
double off_nadir_angle(const Vec3& R_J, const Vec3& p_J);

}  // namespace calib::sim
