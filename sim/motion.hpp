#pragma once
// The truth of a moving misalignment (docs/tracking.md, [misalignment.motion]):
//   theta(t) = theta0 + rate t + A1 cos(w t + phi1) + A2 cos(2 w t + phi2) + b(t),
// the deterministic part the time model of calib/core/time_model.hpp (one
// formula for the truth and the ground fit), b(t) a random walk (Wiener
// process of intensity q, rad^2/s per axis) drawn on knots every
// random_walk_step_s from t = 0 and linear in between (the knots are exact
// samples of the walk; between them the error of the line is a Brownian
// bridge, sigma at most sqrt(q step)/2).
#include <vector>

#include "calib/core/time_model.hpp"
#include "calib/core/types.hpp"
#include "calib/sim/config.hpp"
#include "calib/sim/random.hpp"

namespace calib::sim {

// The harmonics' period of a scenario: period_s, else the Kepler period of its circular orbit.
double motion_period_s(const ScenarioConfig& cfg);

class MisalignmentMotion {
 public:
  MisalignmentMotion() = default;  // constant zero: no motion
  // The walk's knots span [0, t_end_s] and are drawn from rng (only if q > 0).
  MisalignmentMotion(const MotionConfig& m, double period_s, const Vec3& theta0, double t_end_s, Rng& rng);

  [[nodiscard]] Vec3 theta(double t_s) const;          // the whole truth
  [[nodiscard]] Vec3 deterministic(double t_s) const;  // theta0 + rate + harmonics
  [[nodiscard]] const TimeModel& model() const { return model_; }
  [[nodiscard]] const TimeModelCoefficients& coefficients() const { return c_; }

 private:
  TimeModel model_{};
  TimeModelCoefficients c_{TimeModelCoefficients::Zero()};
  double step_s_{10.0};
  std::vector<Vec3> walk_;  // b at k * step_s_; empty = no walk
};

}  // namespace calib::sim
