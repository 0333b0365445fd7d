#pragma once
// Bundle adjustment for unknown markers (method.md section 9, beyond the paper),
// and the bound it is measured against.
//
// Parameters
//   theta        3   C_EK = rot_exp(theta) C*_EK
//   r_m          3   per marker used, as an offset from its initial position
//                    (core triangulate() of all its sightings through C*_EK)
//   eps_i        3   per image, star-tracker error about E axes:
//                    C_JE = C_JE(measured) rot_exp(eps_i), prior N(0, sigma_ST)
//   dR_i         3   per image, GPS error: R_J = R_J(measured) + dR_i, prior N(0, sigma_GPS)
//   s            1   focal scale, f = f* (1 + s), prior N(0, sigma_f)
// Residuals: per sighting of a marker used, the focal-plane centroid predicted
// with the pinhole model of docs/conventions.md (x = f e_x/e_z, y = f e_y/e_z of
// e_K = C_EK^T C_JE^T (R_J - r_m)/|.|) minus the measured one, divided by the
// reading sigma (h/sqrt(3) of the uniform error U(-h, h)); the priors as
// whitened residuals. Robust loss on the centroid residuals only: Huber with
// scale `huber_scale` in sigmas of the 2-D whitened residual (3: the uniform
// reading error, at most sqrt(6) = 2.45 sigma in 2-D, never leaves the
// quadratic region; a misidentified marker, hundreds of sigmas off, has its
// influence bounded). A nuisance whose sigma is zero is held constant.
//
// The bound: the same information matrix (J^T J of the whitened residuals and
// priors, no robust loss) at the truth - noise-free sightings from
// assemble_truth, true theta, true marker positions, zero nuisances - and the
// theta block of its inverse (ceres::Covariance): the Fisher information with
// every nuisance marginalised (markers free, tracker, GPS and focal scale with
// their priors, reading error Gaussian of the same variance).
#include <cstdint>
#include <map>
#include <vector>

#include "calib/core/types.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/sim/sensor_noise.hpp"

namespace calib::ground {

struct BundleAdjustmentOptions {
  bool robust{true};
  double huber_scale{3.0};          // in sigmas (whitened 2-D residual norm)
  int max_iterations{100};
  bool compute_covariance{true};
  double min_image_sigma_m{1e-9};   // floor of the reading sigma (noise-free scenarios)
};

struct BundleAdjustmentResult {
  Mat3 C_EK{Mat3::Identity()};
  Vec3 theta{Vec3::Zero()};          // rot_log(C_EK C*_EK^T)
  Mat3 covariance{Mat3::Zero()};     // of theta, from ceres::Covariance at the solution
  bool covariance_ok{false};
  bool converged{false};
  int iterations{0};
  double initial_cost{0.0};
  double final_cost{0.0};
  std::size_t residual_blocks{0};    // centroid residuals (sightings)
  double focal_scale{0.0};           // s
  std::map<std::uint32_t, Vec3> markers;  // estimated positions in J
};

BundleAdjustmentResult bundle_adjust(const CalibrationData& d, const std::vector<std::uint32_t>& marker_ids,
                                     const SensorNoise& noise, const BundleAdjustmentOptions& opt = {});

// Covariance bound on theta: `truth` from assemble_truth (true camera, so s = 0
// at the truth), the true marker positions, the true C_EK.
Mat3 unknown_marker_bound(const CalibrationData& truth, const std::vector<std::uint32_t>& marker_ids,
                          const std::map<std::uint32_t, Vec3>& true_positions, const Mat3& C_EK_true,
                          const SensorNoise& noise, double min_image_sigma_m = 1e-9);

}  // namespace calib::ground
