#pragma once
// Sensor error models. Each draws from the Rng it is given, in a fixed order,
// and always the same number of variates whatever the outcome, so one
// rejected measurement never shifts the noise of the next.
#include <optional>

#include "calib/core/camera.hpp"
#include "calib/core/sensor_samples.hpp"
#include "calib/core/types.hpp"
#include "calib/sim/random.hpp"

namespace calib::sim {

// Star tracker: C_IE_meas = C_IE_true rot_exp(eps), eps_i ~ N(0, sigma_i) about
// E axes 1, 2, 3 (equivalently q_meas = q_true * q(eps)). 3 normals.
Quat star_tracker_quaternion(const Mat3& C_IE_true, const Vec3& sigma_rad, Rng& rng);

// GPS: R_J + N(0, sigma_R) and V_J + N(0, sigma_V) per axis. 6 normals.
GpsFix gps_fix(double t_s, const Vec3& R_J, const Vec3& V_J, double sigma_R_m, double sigma_V_m_per_s,
               Rng& rng);

// Camera centroid of a ground point r_J seen from R_J with the TRUE camera
// attitude C_JK and the TRUE focal length: project_to_focal_plane of
// e_K = C_JK^T (R_J - r_J) / |.|, plus U(-h, h) per coordinate. 2 uniforms.
// Empty when the point, before or after the reading error, is off the detector.
std::optional<Vec2> camera_centroid(const CameraModel& true_camera, const Mat3& C_JK, const Vec3& R_J,
                                    const Vec3& r_J, double reading_halfwidth_m, Rng& rng);

// Catalogue position: r_J + N(0, sigma) per axis. 3 normals.
Vec3 catalogue_position(const Vec3& r_J, double sigma_per_axis_m, Rng& rng);

}  // namespace calib::sim
