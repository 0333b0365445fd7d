#include "calib/ground/tracking_smoother.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <stdexcept>

#include "calib/core/rotations.hpp"
#include "calib/ground/known_marker_lsq.hpp"

namespace calib::ground {

namespace {

constexpr int kB = kTimeModelCoefficients;  // first random-walk state
constexpr int kF = kB + 3;                  // focal scale

// One image's measurement: y = Hx x + noise of covariance R, at theta_lin.
struct ImageRows {
  Eigen::VectorXd y;
  Eigen::MatrixXd Hx;
  Eigen::MatrixXd R;
};

bool image_rows(const CalibrationData& d, const ImageData& im, const Vec3& theta_lin, const TrackingModel& m,
                ImageRows& out) {
  CalibrationData one;
  one.images = {im};
  one.catalogue = d.catalogue;
  one.camera = d.camera;
  one.C_EK_model = d.C_EK_model;
  const KnownMarkerRows rows = linearise_known_markers(one, rot_exp(theta_lin) * d.C_EK_model, m.noise);
  const auto n = static_cast<Eigen::Index>(2 * rows.rows.size());
  if (n == 0) return false;
  out.y.resize(n);
  out.Hx = Eigen::MatrixXd::Zero(n, kSmootherStates);
  Eigen::MatrixXd A(n, 6);
  out.R = Eigen::MatrixXd::Zero(n, n);
  const Eigen::Matrix<double, 3, kSmootherStates> S = theta_selector(m.time, im.t_s);
  for (std::size_t k = 0; k < rows.rows.size(); ++k) {
    const SightingRows& r = rows.rows[k];
    const auto i = static_cast<Eigen::Index>(2 * k);
    // z = H dtheta with theta = theta_lin + dtheta to first order: y = z + H theta_lin = H theta.
    out.y.segment<2>(i) = r.z + r.H * theta_lin;
    out.Hx.middleRows<2>(i) = r.H * S;
    out.Hx.block<2, 1>(i, kF) = r.focal_error;
    A.middleRows<2>(i) = r.image_errors;
    out.R.block<2, 2>(i, i) += r.reading + r.marker_error * r.marker_error.transpose();
  }
  out.R += A * A.transpose();
  return true;
}

SmootherMat prior(const TrackingModel& m, double span_s) {
  SmootherVec v = SmootherVec::Zero();
  v.segment<3>(0).setConstant(m.theta0_prior_rad * m.theta0_prior_rad);
  const double rate = m.motion_prior_rad / std::max(span_s, 1.0);
  v.segment<3>(3).setConstant(rate * rate);
  v.segment<12>(6).setConstant(m.motion_prior_rad * m.motion_prior_rad);
  v(kF) = 1.0;  // the focal error is in units of its sigma (known_marker_lsq.hpp)
  return v.asDiagonal();
}

TrackedTheta tracked(const ImageData& im, const TrackingModel& m, const SmootherVec& x, const SmootherMat& P) {
  const Eigen::Matrix<double, 3, kSmootherStates> S = theta_selector(m.time, im.t_s);
  return TrackedTheta{im.t_s, im.image_id, S * x, S * P * S.transpose()};
}

// One forward and backward pass at the linearisation points theta_lin (per image).
TrackingFit one_pass(const CalibrationData& d, const TrackingModel& m, const std::vector<Vec3>& theta_lin) {
  const std::size_t n = d.images.size();
  std::vector<SmootherVec> xf(n), xp(n);
  std::vector<SmootherMat> Pf(n), Pp(n);
  std::vector<bool> seen(n, false);
  SmootherVec x = SmootherVec::Zero();
  SmootherMat P = prior(m, d.images.back().t_s - d.images.front().t_s);
  double t_prev = d.images.front().t_s;
  TrackingFit fit;
  for (std::size_t k = 0; k < n; ++k) {
    const ImageData& im = d.images[k];
    const double dt = std::max(im.t_s - t_prev, 0.0);
    P.block<3, 3>(kB, kB) += Mat3((m.random_walk_rad2_per_s * dt).asDiagonal());
    t_prev = im.t_s;
    xp[k] = x;
    Pp[k] = P;
    ImageRows r;
    if (image_rows(d, im, theta_lin[k], m, r)) {
      const Eigen::MatrixXd PHt = P * r.Hx.transpose();
      const Eigen::MatrixXd S = r.Hx * PHt + r.R;
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
      const Eigen::MatrixXd K = ldlt.solve(PHt.transpose()).transpose();
      x += K * (r.y - r.Hx * x);
      const SmootherMat IKH = SmootherMat::Identity() - K * r.Hx;
      P = IKH * P * IKH.transpose() + K * r.R * K.transpose();  // Joseph form
      P = 0.5 * (P + P.transpose()).eval();
      seen[k] = true;
    }
    xf[k] = x;
    Pf[k] = P;
    fit.filtered.push_back(tracked(im, m, x, P));
  }
  if (std::find(seen.begin(), seen.end(), true) == seen.end()) {
    throw std::runtime_error("smooth_campaign: no image with a catalogued sighting");
  }
  // Rauch-Tung-Striebel, F = I: A_k = Pf_k Pp_{k+1}^-1.
  std::vector<SmootherVec> xs(n);
  std::vector<SmootherMat> Ps(n);
  xs[n - 1] = xf[n - 1];
  Ps[n - 1] = Pf[n - 1];
  for (std::size_t k = n - 1; k-- > 0;) {
    const SmootherMat A = Pp[k + 1].ldlt().solve(Pf[k]).transpose();
    xs[k] = xf[k] + A * (xs[k + 1] - xp[k + 1]);
    Ps[k] = Pf[k] + A * (Ps[k + 1] - Pp[k + 1]) * A.transpose();
  }
  fit.smoothed.reserve(n);
  for (std::size_t k = 0; k < n; ++k) fit.smoothed.push_back(tracked(d.images[k], m, xs[k], Ps[k]));
  fit.coefficients = xs[0].head<kTimeModelCoefficients>();
  fit.coefficient_covariance = Ps[0].topLeftCorner<kTimeModelCoefficients, kTimeModelCoefficients>();
  return fit;
}

}  // namespace

Eigen::Matrix<double, 3, kSmootherStates> theta_selector(const TimeModel& m, double t_s) {
  Eigen::Matrix<double, 3, kSmootherStates> S = Eigen::Matrix<double, 3, kSmootherStates>::Zero();
  S.leftCols<kTimeModelCoefficients>() = time_model_jacobian(m, t_s);
  S.block<3, 3>(0, kB).setIdentity();
  return S;
}

TrackingFit smooth_campaign(const CalibrationData& d, const TrackingModel& m) {
  if (d.images.empty()) throw std::runtime_error("smooth_campaign: no images");
  if (m.iterations < 1) throw std::runtime_error("smooth_campaign: iterations < 1");
  std::vector<Vec3> theta_lin(d.images.size(), Vec3::Zero());
  TrackingFit fit;
  for (int it = 0; it < m.iterations; ++it) {
    fit = one_pass(d, m, theta_lin);
    for (std::size_t k = 0; k < theta_lin.size(); ++k) theta_lin[k] = fit.smoothed[k].theta;
  }
  return fit;
}

}  // namespace calib::ground
