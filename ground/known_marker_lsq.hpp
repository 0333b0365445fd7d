#pragma once
// Batch estimators for known markers (eq. 10) and the Cramér-Rao-type bound.
//
//  lsq_once      the paper's LSQ: the rows of (10) at C*_EK, equal weights,
//                linearised once.
//  lsq_iterated  Gauss-Newton: relinearised at each iterate and weighted by the
//                full covariance of the sensor errors (star tracker per image,
//                GPS per image, catalogue per marker - common to every image of
//                that marker -, focal-length scale common to all, centroid
//                reading error), iterated to convergence.
//  bound         (H^T R^-1 H)^-1 at the truth: the Fisher information of all
//                measurements with every nuisance marginalised with its prior
//                (the reading error, uniform in the simulation, is taken as
//                Gaussian of the same variance).
//
// Each marker sighting contributes two rows: the components of e_J - e*_J on
// two unit vectors orthogonal to e_J (the third row of (10) is the dependent one).
#include <Eigen/Core>
#include <vector>

#include "calib/core/types.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/sim/sensor_noise.hpp"

namespace calib::ground {

// One catalogued sighting linearised at some C_EK: its two rows z = H dtheta +
// noise, and the noise as unit-variance errors through sigma-scaled
// sensitivities: the errors of its image (tracker attitude, GPS position), of
// its marker (catalogue position), the focal-length scale common to all
// images, and the reading error of this sighting alone.
struct SightingRows {
  int image{0};   // 0.. over the images with a catalogued sighting, in data order
  int marker{0};  // 0.. over the catalogued markers seen, in order of first sighting
  Eigen::Vector2d z{Eigen::Vector2d::Zero()};
  Eigen::Matrix<double, 2, 3> H{Eigen::Matrix<double, 2, 3>::Zero()};
  Eigen::Matrix<double, 2, 6> image_errors{Eigen::Matrix<double, 2, 6>::Zero()};  // tracker (3), then GPS (3)
  Eigen::Matrix<double, 2, 3> marker_error{Eigen::Matrix<double, 2, 3>::Zero()};
  Eigen::Vector2d focal_error{Eigen::Vector2d::Zero()};
  Eigen::Matrix2d reading{Eigen::Matrix2d::Zero()};  // covariance of the reading error
};

// Every catalogued sighting at C_EK, image by image. Its covariance is
//   R = A A^T + blockdiag(reading),
// A the sensitivities to the shared errors laid side by side (6 columns per
// image, 3 per marker, 1 focal).
struct KnownMarkerRows {
  std::vector<SightingRows> rows;  // grouped by image, images in increasing order
  int n_images{0};
  int n_markers{0};
};
KnownMarkerRows linearise_known_markers(const CalibrationData& d, const Mat3& C_EK, const SensorNoise& noise);

// The weighted normal equations of theta with every shared error marginalised:
//   information = H^T R^-1 H,  b = H^T R^-1 z,  chi_square = z^T R^-1 z.
// R is never formed. The shared errors are estimated jointly with theta under
// their unit priors (the same thing: Woodbury), and eliminated by Schur
// complements: each image's 6 errors in a 6x6 block of its own, then the
// markers' and the focal error (3 n_markers + 1) together. The cost is linear
// in the images (not cubic in the rows, as a dense R is).
struct WeightedNormalEquations {
  Mat3 information{Mat3::Zero()};
  Vec3 b{Vec3::Zero()};
  double chi_square{0.0};
  int rows{0};  // scalar rows (2 per sighting)
};
WeightedNormalEquations weighted_normal_equations(const KnownMarkerRows& rows);

struct BatchEstimate {
  Mat3 C_EK{Mat3::Identity()};
  Vec3 theta{Vec3::Zero()};          // rot_log(C_EK C*_EK^T)
  Mat3 covariance{Mat3::Zero()};     // as the estimator itself reports it
  int iterations{0};
  bool converged{false};
};

BatchEstimate lsq_once(const CalibrationData& d);
BatchEstimate lsq_iterated(const CalibrationData& d, const SensorNoise& noise, int max_iterations = 20,
                           double tolerance_rad = 1e-12);

// Covariance bound on theta for the geometry in `truth` (see assemble_truth) at
// the true C_EK.
Mat3 known_marker_bound(const CalibrationData& truth, const Mat3& C_EK_true, const SensorNoise& noise);

}  // namespace calib::ground
