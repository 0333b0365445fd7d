#include "calib/ground/tracking_smoother.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <map>
#include <stdexcept>

#include "calib/core/rotations.hpp"
#include "calib/ground/known_marker_lsq.hpp"

namespace calib::ground {

namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr int kB = kTimeModelCoefficients;  // first random-walk state
constexpr int kF = kB + 3;                  // focal scale
constexpr int kSlot0 = kSmootherStates;     // first marker slot

// One image's measurement: y = Hx x + noise of covariance R, at theta_lin;
// the catalogued markers it sees, in row order.
struct ImageRows {
  VectorXd y;
  MatrixXd Hx;
  MatrixXd R;
  std::vector<std::uint32_t> markers;
};

// Marker slots: which marker each holds, when it was last seen (0 = free).
struct Slots {
  std::vector<std::uint32_t> marker;
  std::vector<std::size_t> last_seen;
  // The slot of `id`, taking the least recently seen one if it has none;
  // `renewed` says a fresh catalogue error starts there.
  int take(std::uint32_t id, std::size_t now, bool& renewed) {
    for (std::size_t k = 0; k < marker.size(); ++k) {
      if (last_seen[k] != 0 && marker[k] == id) {
        last_seen[k] = now;
        renewed = false;
        return static_cast<int>(k);
      }
    }
    const auto k = static_cast<std::size_t>(std::min_element(last_seen.begin(), last_seen.end()) - last_seen.begin());
    marker[k] = id;
    last_seen[k] = now;
    renewed = true;
    return static_cast<int>(k);
  }
};

bool has_catalogued_sighting(const CalibrationData& d, const ImageData& im) {
  return std::any_of(im.sightings.begin(), im.sightings.end(),
                     [&](const Sighting& s) { return d.catalogue.count(s.marker_id) != 0; });
}

int slot_count(const CalibrationData& d) {
  std::size_t most = 1;
  for (const ImageData& im : d.images) {
    const auto n = static_cast<std::size_t>(std::count_if(im.sightings.begin(), im.sightings.end(),
                                                          [&](const Sighting& s) { return d.catalogue.count(s.marker_id) != 0; }));
    most = std::max(most, n);
  }
  return static_cast<int>(2 * most);
}

// The rows of image `im` at theta_lin; the marker columns are filled by the caller (slots).
ImageRows image_rows(const CalibrationData& d, const ImageData& im, const Vec3& theta_lin, const TrackingModel& m,
                     Index n_states, std::vector<Eigen::Matrix<double, 2, 3>>& marker_cols) {
  CalibrationData one;
  one.images = {im};
  one.catalogue = d.catalogue;
  one.camera = d.camera;
  one.C_EK_model = d.C_EK_model;
  const KnownMarkerRows rows = linearise_known_markers(one, rot_exp(theta_lin) * d.C_EK_model, m.noise);
  const auto n = static_cast<Index>(2 * rows.rows.size());
  ImageRows out;
  out.y.resize(n);
  out.Hx = MatrixXd::Zero(n, n_states);
  out.R = MatrixXd::Zero(n, n);
  MatrixXd A(n, 6);
  const Eigen::Matrix<double, 3, kSmootherStates> S = theta_selector(m.time, im.t_s);
  for (const Sighting& s : im.sightings) {
    if (d.catalogue.count(s.marker_id) != 0) out.markers.push_back(s.marker_id);  // linearise_known_markers' order
  }
  marker_cols.clear();
  for (std::size_t k = 0; k < rows.rows.size(); ++k) {
    const SightingRows& r = rows.rows[k];
    const auto i = static_cast<Index>(2 * k);
    // z = H dtheta with theta = theta_lin + dtheta to first order: y = z + H theta_lin = H theta.
    out.y.segment<2>(i) = r.z + r.H * theta_lin;
    out.Hx.block<2, kSmootherStates>(i, 0) = r.H * S;
    out.Hx.block<2, 1>(i, kF) = r.focal_error;
    marker_cols.push_back(r.marker_error);
    A.middleRows<2>(i) = r.image_errors;
    out.R.block<2, 2>(i, i) += r.reading;
  }
  out.R += A * A.transpose();
  return out;
}

MatrixXd prior(const TrackingModel& m, double span_s, Index n_states) {
  VectorXd v = VectorXd::Zero(n_states);
  v.segment<3>(0).setConstant(m.theta0_prior_rad * m.theta0_prior_rad);
  const double rate = m.motion_prior_rad / std::max(span_s, 1.0);
  v.segment<3>(3).setConstant(rate * rate);
  v.segment<12>(6).setConstant(m.motion_prior_rad * m.motion_prior_rad);
  for (int k = 0; k < kTimeModelTerms; ++k) {
    if (!m.terms[static_cast<std::size_t>(k)]) v.segment<3>(3 * k).setZero();  // left out: held at zero
  }
  v(kF) = 1.0;  // the focal and catalogue errors are in units of their sigmas (known_marker_lsq.hpp)
  return v.asDiagonal();
}

TrackedTheta tracked(const ImageData& im, const TrackingModel& m, const VectorXd& x, const MatrixXd& P) {
  const Eigen::Matrix<double, 3, kSmootherStates> S = theta_selector(m.time, im.t_s);
  const auto L = P.topLeftCorner<kSmootherStates, kSmootherStates>();
  return TrackedTheta{im.t_s, im.image_id, S * x.head<kSmootherStates>(), S * L * S.transpose()};
}

// What the forward pass keeps per image for the backward one.
struct Step {
  VectorXd xf, xp;
  MatrixXd Pf, Pp;
  std::vector<Index> reset;  // marker-slot states renewed in this image's prediction (F = 0 there)
};

void measurement_update(const ImageRows& r, VectorXd& x, MatrixXd& P) {
  const MatrixXd PHt = P * r.Hx.transpose();
  const MatrixXd S = r.Hx * PHt + r.R;
  const Eigen::LDLT<MatrixXd> ldlt(S);
  const MatrixXd K = ldlt.solve(PHt.transpose()).transpose();
  x += K * (r.y - r.Hx * x);
  const MatrixXd IKH = MatrixXd::Identity(P.rows(), P.cols()) - K * r.Hx;
  P = IKH * P * IKH.transpose() + K * r.R * K.transpose();  // Joseph form
  P = 0.5 * (P + P.transpose()).eval();
}

// Rauch-Tung-Striebel: x_p(k+1) = F x_f(k), F = I but 0 on the states reset
// at k+1; A_k = Pf_k F^T Pp_{k+1}^-1 (LDLT: a zero pivot, the walk without
// noise, contributes nothing).
void backward(const CalibrationData& d, const TrackingModel& m, const std::vector<Step>& steps, TrackingFit& fit) {
  const std::size_t n = steps.size();
  VectorXd xs = steps[n - 1].xf;
  MatrixXd Ps = steps[n - 1].Pf;
  std::vector<TrackedTheta> smoothed(n);
  smoothed[n - 1] = tracked(d.images[n - 1], m, xs, Ps);
  for (std::size_t k = n - 1; k-- > 0;) {
    const Step& next = steps[k + 1];
    MatrixXd PfFt = steps[k].Pf;
    for (const Index i : next.reset) PfFt.col(i).setZero();
    const MatrixXd A = next.Pp.ldlt().solve(PfFt.transpose()).transpose();
    xs = steps[k].xf + A * (xs - next.xp);
    Ps = steps[k].Pf + A * (Ps - next.Pp) * A.transpose();
    smoothed[k] = tracked(d.images[k], m, xs, Ps);
  }
  fit.smoothed = std::move(smoothed);
  fit.coefficients = xs.head<kTimeModelCoefficients>();
  fit.coefficient_covariance = Ps.topLeftCorner<kTimeModelCoefficients, kTimeModelCoefficients>();
}

// One forward and backward pass at the linearisation points theta_lin (per image).
TrackingFit one_pass(const CalibrationData& d, const TrackingModel& m, const std::vector<Vec3>& theta_lin) {
  const std::size_t n = d.images.size();
  const int n_slots = slot_count(d);
  const Index N = kSmootherStates + 3 * n_slots;
  Slots slots{std::vector<std::uint32_t>(static_cast<std::size_t>(n_slots), 0),
              std::vector<std::size_t>(static_cast<std::size_t>(n_slots), 0)};
  std::vector<Step> steps(n);
  VectorXd x = VectorXd::Zero(N);
  MatrixXd P = prior(m, d.images.back().t_s - d.images.front().t_s, N);
  double t_prev = d.images.front().t_s;
  TrackingFit fit;
  bool any = false;
  std::vector<Eigen::Matrix<double, 2, 3>> marker_cols;
  for (std::size_t k = 0; k < n; ++k) {
    const ImageData& im = d.images[k];
    Step& st = steps[k];
    // Prediction: the walk grows; a marker slot taken by a new marker is reset to its prior.
    P.block<3, 3>(kB, kB) += Mat3((m.random_walk_rad2_per_s * std::max(im.t_s - t_prev, 0.0)).asDiagonal());
    t_prev = im.t_s;
    ImageRows r;
    const bool seen = has_catalogued_sighting(d, im);
    if (seen) {
      r = image_rows(d, im, theta_lin[k], m, N, marker_cols);
      for (std::size_t j = 0; j < r.markers.size(); ++j) {
        bool renewed = false;
        const Index s0 = kSlot0 + 3 * slots.take(r.markers[j], k + 1, renewed);
        if (renewed) {
          for (Index i = s0; i < s0 + 3; ++i) st.reset.push_back(i);
          x.segment<3>(s0).setZero();
          P.middleRows<3>(s0).setZero();
          P.middleCols<3>(s0).setZero();
          P.block<3, 3>(s0, s0).setIdentity();
        }
        r.Hx.block<2, 3>(static_cast<Index>(2 * j), s0) = marker_cols[j];
      }
    }
    st.xp = x;
    st.Pp = P;
    if (seen) {
      measurement_update(r, x, P);
      any = true;
    }
    st.xf = x;
    st.Pf = P;
    fit.filtered.push_back(tracked(im, m, x, P));
  }
  if (!any) throw std::runtime_error("smooth_campaign: no image with a catalogued sighting");
  backward(d, m, steps, fit);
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
