#pragma once
// Inertial (GCRS, frame I) to Earth-fixed (ITRS, frame J) rotation C_JI, from
// ERFA's IAU 2006/2000A model. The same function serves the simulator (truth)
// and the flight code (C_JE = C_JI C_IE from the star tracker's inertial attitude).
//
// Time: the sim clock counts seconds t from an epoch given as a UTC Julian date.
// TT = UTC + (TAI - UTC) + 32.184 s; UT1 = UTC + (UT1 - UTC). Polar motion xp, yp.
#include "calib/core/types.hpp"

namespace calib {

struct EarthOrientationParams {
  double epoch_jd_utc{2461213.0};   // 2026-06-21T12:00:00 UTC
  double tai_minus_utc_s{37.0};
  double ut1_minus_utc_s{0.0};
  double xp_rad{0.0};
  double yp_rad{0.0};
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.epoch_jd_utc, s.tai_minus_utc_s, s.ut1_minus_utc_s, s.xp_rad, s.yp_rad);
  }
};

// C_JI at sim time t_s (seconds since the epoch): ERFA's eraC2t06a, bit for bit.
Mat3 itrs_from_gcrs(const EarthOrientationParams& eop, double t_s);

// The two parts of C_JI = W R3(ERA) Q: Q, GCRS to CIRS, the celestial
// intermediate frame: precession-nutation, IAU 2006/2000A, whose 1365-term
// nutation series is ~95 % of the cost; and the rest at t_s (Earth rotation
// angle, polar motion).
// itrs_from_gcrs(eop, t, celestial_to_intermediate(eop, t)) equals itrs_from_gcrs(eop, t).
Mat3 celestial_to_intermediate(const EarthOrientationParams& eop, double t_s);
Mat3 itrs_from_gcrs(const EarthOrientationParams& eop, double t_s, const Mat3& Q);

// Onboard, Q is evaluated on a grid of this step and held between grid points
// (precession_nutation_grid_time; the flight default of TaskConfig's
// precession_nutation_hold_s): Q moves by at most ~0.02 mas/s (precession
// ~0.0016 mas/s, the 13.7-day nutation term ~0.001 mas/s, and the short-period terms),
// so a 60 s hold errs by well under 1 mas against the tracker's 5 arcsec; the test
// EarthOrientation.HeldPrecessionNutationErrsBelowAMilliarcsecond measures it over a day.
inline constexpr double kPrecessionNutationStepS = 60.0;
// The grid point of step step_s whose Q serves time t_s (t_s itself for a step
// of 0: the full model): a function of t_s alone, so the result does not
// depend on what was evaluated before (replay, restart).
double precession_nutation_grid_time(double t_s, double step_s);

// Earth's rotation rate used to map inertial to Earth-fixed velocity, rad/s.
inline constexpr double kEarthRotationRate = 7.292115146706979e-5;
// Earth's gravitational parameter GM (WGS-84 / EGM96), m^3/s^2.
inline constexpr double kEarthMu = 3.986004418e14;

// Where a spacecraft at R_J with Earth-fixed velocity V_J (ITRS) is dt_s later:
// second order in dt, with point-mass gravity and the rotating frame's Coriolis
// and centrifugal terms (about the ITRS z axis). J2 and drag are left out: at
// 700 km they move the prediction by about 1 cm after 1 s and 20 cm after 5 s.
// The GPS plausibility check of the task (TaskConfig::gps_max_jump_m).
Vec3 predict_earth_fixed_position(const Vec3& R_J, const Vec3& V_J, double dt_s);

}  // namespace calib
