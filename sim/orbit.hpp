#pragma once
// The spacecraft orbit in GCRS (frame I): point mass + J2 about Earth's pole,
// integrated once per scenario by fixed-step RK4 and read back at any time by
// cubic Hermite interpolation between the stored steps (position from position
// and velocity, velocity from velocity and acceleration). Position error
// against a 0.25 s integration, worst over the span (RK4 dominates, ~h^4):
//   step 5 s: 2.7 mm over 3 revolutions, 18 mm over 15;
//   step 2 s: 0.06 mm over 3 revolutions, 0.33 mm over 15 (the default);
//   step 1 s: 0.003 mm / 0.02 mm.
// tests/sim/test_orbit.cpp checks the default against a 0.5 s step.
#include <vector>

#include "calib/core/earth_orientation.hpp"
#include "calib/core/types.hpp"
#include "calib/sim/config.hpp"

namespace calib::sim {

// WGS-84 / EGM2008 constants.
using calib::kEarthMu;  // m^3/s^2 (calib/core/earth_orientation.hpp)
inline constexpr double kEarthRadius = 6378137.0;        // m, equatorial (also the J2 reference)
inline constexpr double kEarthJ2 = 1.0826267e-3;

struct OrbitState {
  Vec3 R_I;  // m
  Vec3 V_I;  // m/s
};

// Point mass + J2 acceleration in I; `pole` is Earth's unit spin axis in I.
Vec3 gravity_acceleration(const Vec3& R_I, const Vec3& pole);

// Keplerian period of the configured radius: used only to place passes nominally.
double circular_period_s(const OrbitConfig& cfg);

class Orbit {
 public:
  // Integrates from t = 0 (the epoch) to at least t_end_s.
  Orbit(const OrbitConfig& cfg, const Vec3& pole_I, double t_end_s);

  // State at t in [0, t_end]; throws std::out_of_range outside.
  [[nodiscard]] OrbitState state(double t_s) const;

  [[nodiscard]] const Vec3& pole() const { return pole_; }
  [[nodiscard]] double t_end() const { return step_ * static_cast<double>(R_.size() - 1); }

 private:
  double step_;
  Vec3 pole_;
  std::vector<Vec3> R_, V_, A_;
};

// Initial GCRS state of the circular orbit described by `cfg`, in the frame
// whose z is `pole` and whose x is GCRS x projected on that equator.
OrbitState initial_state(const OrbitConfig& cfg, const Vec3& pole_I);

}  // namespace calib::sim
