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

#include "calib/core/types.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/sim/sensor_noise.hpp"

namespace calib::ground {

struct LinearSystem {
  Eigen::VectorXd z;  // residuals at the linearisation point
  Eigen::MatrixXd H;  // d(e*)/d(theta) rows: z = H dtheta + noise
  Eigen::MatrixXd R;  // covariance of the noise of z
};

// Rows of every catalogued sighting at C_EK (R filled only when `with_covariance`).
LinearSystem linearise_known_markers(const CalibrationData& d, const Mat3& C_EK, const SensorNoise& noise,
                                     bool with_covariance);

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
