#include "calib/sim/motion.hpp"

#include <algorithm>
#include <cmath>

namespace calib::sim {

double motion_period_s(const ScenarioConfig& cfg) {
  if (cfg.misalignment.motion.period_s > 0.0) return cfg.misalignment.motion.period_s;
  // WGS-84 equatorial radius and GM (the altitude is above the former, config.hpp).
  const double a = 6378137.0 + cfg.orbit.altitude_m;
  return 2.0 * 3.14159265358979323846 * std::sqrt(a * a * a / 3.986004418e14);
}

MisalignmentMotion::MisalignmentMotion(const MotionConfig& m, double period_s, const Vec3& theta0, double t_end_s,
                                       Rng& rng)
    : model_{period_s, 0.0}, step_s_(m.random_walk_step_s) {
  c_.segment<3>(0) = theta0;
  c_.segment<3>(3) = m.rate_rad_per_s;
  Vec3 cc, sc;
  harmonic_coefficients(m.amplitude1_rad, m.phase1_rad, cc, sc);
  c_.segment<3>(6) = cc;
  c_.segment<3>(9) = sc;
  harmonic_coefficients(m.amplitude2_rad, m.phase2_rad, cc, sc);
  c_.segment<3>(12) = cc;
  c_.segment<3>(15) = sc;
  if (m.random_walk_rad2_per_s.squaredNorm() == 0.0) return;
  const Vec3 sigma = (m.random_walk_rad2_per_s * step_s_).cwiseSqrt();
  const auto n = static_cast<std::size_t>(std::ceil(std::max(t_end_s, 0.0) / step_s_)) + 2;
  walk_.reserve(n);
  Vec3 b = Vec3::Zero();
  walk_.push_back(b);
  for (std::size_t k = 1; k < n; ++k) {
    for (int i = 0; i < 3; ++i) b(i) += rng.normal(sigma(i));
    walk_.push_back(b);
  }
}

Vec3 MisalignmentMotion::deterministic(double t_s) const { return time_model_theta(model_, c_, t_s); }

Vec3 MisalignmentMotion::theta(double t_s) const {
  Vec3 theta = deterministic(t_s);
  if (walk_.empty()) return theta;
  const double u = std::clamp(t_s / step_s_, 0.0, static_cast<double>(walk_.size() - 1));
  const auto k = std::min(static_cast<std::size_t>(u), walk_.size() - 2);
  const double f = u - static_cast<double>(k);
  return theta + (1.0 - f) * walk_[k] + f * walk_[k + 1];
}

}  // namespace calib::sim
