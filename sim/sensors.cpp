#include "calib/sim/sensors.hpp"

#include <cmath>

#include "calib/core/rotations.hpp"

namespace calib::sim {

namespace {
Vec3 normal3(Rng& rng, const Vec3& sigma) {
  const double a = rng.normal(sigma(0));
  const double b = rng.normal(sigma(1));
  const double c = rng.normal(sigma(2));
  return {a, b, c};
}
}  // namespace

Quat star_tracker_quaternion(const Mat3& C_IE_true, const Vec3& sigma_rad, Rng& rng) {
  const Vec3 eps = normal3(rng, sigma_rad);
  return quaternion_from_dcm(C_IE_true * rot_exp(eps));
}

GpsFix gps_fix(double t_s, const Vec3& R_J, const Vec3& V_J, double sigma_R_m, double sigma_V_m_per_s,
               Rng& rng) {
  GpsFix f;
  f.t_s = t_s;
  f.R_J = R_J + normal3(rng, Vec3::Constant(sigma_R_m));
  f.V_J = V_J + normal3(rng, Vec3::Constant(sigma_V_m_per_s));
  return f;
}

std::optional<Vec2> camera_centroid(const CameraModel& true_camera, const Mat3& C_JK, const Vec3& R_J,
                                    const Vec3& r_J, double reading_halfwidth_m, Rng& rng) {
  const double ex = rng.uniform(-reading_halfwidth_m, reading_halfwidth_m);
  const double ey = rng.uniform(-reading_halfwidth_m, reading_halfwidth_m);
  const Vec3 e_K = C_JK.transpose() * (R_J - r_J).normalized();
  const Result<Vec2> p = project_to_focal_plane(true_camera, e_K);
  if (!p.ok()) return std::nullopt;
  const Vec2 c = p.value + Vec2(ex, ey);
  // The reading error may push an edge marker just off the detector, where
  // the flight code would reject it: do not report it either.
  if (std::abs(c.x()) > true_camera.half_width_x_m || std::abs(c.y()) > true_camera.half_width_y_m) {
    return std::nullopt;
  }
  return c;
}

Vec3 catalogue_position(const Vec3& r_J, double sigma_per_axis_m, Rng& rng) {
  return r_J + normal3(rng, Vec3::Constant(sigma_per_axis_m));
}

}  // namespace calib::sim
