#pragma once
// Central finite differences for Jacobian tests.
#include <Eigen/Core>

namespace calib::synth {

// d f / d x at x0 by central differences with step h; f maps R^3 to R^M.
template <int M, class F>
Eigen::Matrix<double, M, 3> numeric_jacobian(F f, const Eigen::Vector3d& x0, double h) {
  Eigen::Matrix<double, M, 3> J;
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d dx = Eigen::Vector3d::Zero();
    dx(k) = h;
    J.col(k) = (f(x0 + dx) - f(x0 - dx)) / (2.0 * h);
  }
  return J;
}

// Largest element difference relative to the largest element of the reference.
template <class A, class B>
double relative_error(const A& a, const B& b) {
  return (a - b).cwiseAbs().maxCoeff() / b.cwiseAbs().maxCoeff();
}

}  // namespace calib::synth
