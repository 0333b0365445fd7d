#include "calib/sim/orbit.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace calib::sim {

Vec3 gravity_acceleration(const Vec3& R_I, const Vec3& pole) {
  const double r2 = R_I.squaredNorm();
  const double r = std::sqrt(r2);
  const double z = R_I.dot(pole);
  const Vec3 kepler = -kEarthMu / (r2 * r) * R_I;
  const double k = -1.5 * kEarthJ2 * kEarthMu * kEarthRadius * kEarthRadius / (r2 * r2 * r);
  return kepler + k * ((1.0 - 5.0 * z * z / r2) * R_I + 2.0 * z * pole);
}

OrbitState initial_state(const OrbitConfig& cfg, const Vec3& pole_I) {
  const Vec3 z = pole_I.normalized();
  const Vec3 x = (Vec3::UnitX() - Vec3::UnitX().dot(z) * z).normalized();
  const Vec3 y = z.cross(x);
  const double r = kEarthRadius + cfg.altitude_m;
  const double v = std::sqrt(kEarthMu / r);
  const double cO = std::cos(cfg.raan_rad), sO = std::sin(cfg.raan_rad);
  const double ci = std::cos(cfg.inclination_rad), si = std::sin(cfg.inclination_rad);
  const double cu = std::cos(cfg.arg_latitude_rad), su = std::sin(cfg.arg_latitude_rad);
  const Vec3 node = cO * x + sO * y;                        // ascending node direction
  const Vec3 normal_in_plane = ci * (-sO * x + cO * y) + si * z;  // 90 deg ahead of the node
  return {r * (cu * node + su * normal_in_plane), v * (-su * node + cu * normal_in_plane)};
}

double circular_period_s(const OrbitConfig& cfg) {
  const double r = kEarthRadius + cfg.altitude_m;
  return 2.0 * kPi * std::sqrt(r * r * r / kEarthMu);
}

Orbit::Orbit(const OrbitConfig& cfg, const Vec3& pole_I, double t_end_s)
    : step_(cfg.step_s), pole_(pole_I.normalized()) {
  if (!(t_end_s >= 0.0) || !(step_ > 0.0)) throw std::invalid_argument("Orbit: bad time span");
  const auto n = static_cast<std::size_t>(std::ceil(t_end_s / step_)) + 1;
  R_.resize(n + 1);
  V_.resize(n + 1);
  A_.resize(n + 1);
  OrbitState s = initial_state(cfg, pole_);
  const double h = step_;
  const auto f = [this](const Vec3& R) { return gravity_acceleration(R, pole_); };
  for (std::size_t j = 0; j <= n; ++j) {
    R_[j] = s.R_I;
    V_[j] = s.V_I;
    A_[j] = f(s.R_I);
    if (j == n) break;
    const Vec3 k1v = A_[j], k1r = s.V_I;
    const Vec3 k2v = f(s.R_I + 0.5 * h * k1r), k2r = s.V_I + 0.5 * h * k1v;
    const Vec3 k3v = f(s.R_I + 0.5 * h * k2r), k3r = s.V_I + 0.5 * h * k2v;
    const Vec3 k4v = f(s.R_I + h * k3r), k4r = s.V_I + h * k3v;
    s.R_I += h / 6.0 * (k1r + 2.0 * k2r + 2.0 * k3r + k4r);
    s.V_I += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
  }
}

OrbitState Orbit::state(double t_s) const {
  if (!(t_s >= 0.0) || t_s > t_end()) {
    throw std::out_of_range("Orbit::state: t = " + std::to_string(t_s) + " s outside [0, " +
                            std::to_string(t_end()) + "]");
  }
  auto j = static_cast<std::size_t>(std::floor(t_s / step_));
  if (j >= R_.size() - 1) j = R_.size() - 2;
  const double h = step_;
  const double s = (t_s - static_cast<double>(j) * h) / h;
  // Cubic Hermite basis; at s == 0 it returns the stored node exactly.
  const double s2 = s * s, s3 = s2 * s;
  const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s;
  const double h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
  return {h00 * R_[j] + h10 * h * V_[j] + h01 * R_[j + 1] + h11 * h * V_[j + 1],
          h00 * V_[j] + h10 * h * A_[j] + h01 * V_[j + 1] + h11 * h * A_[j + 1]};
}

}  // namespace calib::sim
