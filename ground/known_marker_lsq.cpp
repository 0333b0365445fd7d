#include "calib/ground/known_marker_lsq.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Householder>
#include <algorithm>
#include <map>
#include <stdexcept>
#include <vector>

#include "calib/core/measurement.hpp"
#include "calib/core/rotations.hpp"

namespace calib::ground {

namespace {

SightingRows sighting_rows(const ImageData& im, const Sighting& s, const Vec3& r_J, const Mat3& C_EK,
                           const CameraModel& camera, const SensorNoise& noise) {
  const auto r = known_marker_rows(im.C_JE, C_EK, s.e_K, im.R_J, r_J);
  if (!r.ok()) throw std::runtime_error(std::string("known_marker_rows: ") + to_string(r.status));
  // The basis is taken from the measured direction e_J, which does not move
  // with the linearisation point: the rows of every iteration are then in
  // the frame of the covariance factorised at the first one.
  const Vec3 e_meas = r.value.z + r.value.e_model_J;
  const auto B = tangent_basis(e_meas);
  const Vec3 p_K(s.x_m, s.y_m, camera.focal_length_m);
  const auto sens = known_marker_sensitivities<2>(B, im.C_JE, C_EK, s.e_K, p_K, im.R_J, r_J);
  if (!sens.ok()) throw std::runtime_error(std::string("known_marker_sensitivities: ") + to_string(sens.status));
  const KnownMarkerSensitivities<2>& e = sens.value;
  SightingRows row;
  row.z = B.transpose() * r.value.z;
  row.H = B.transpose() * r.value.H;
  row.image_errors << e.tracker * noise.star_tracker_sigma_rad.asDiagonal(), e.spacecraft * noise.gps_sigma_m;
  row.marker_error = e.marker * noise.catalogue_sigma_m;
  row.focal_error = e.focal_scale * noise.focal_rel_sigma;
  // A floor of (1e-12 rad)^2 keeps R invertible in noise-free test scenarios;
  // real sensor variances are ~1e-11 and above.
  row.reading = e.centroid * e.centroid.transpose() * (noise.image_sigma_m * noise.image_sigma_m) +
                1e-24 * Eigen::Matrix2d::Identity();
  return row;
}

// The shared errors are parameters of unit prior. One image's rows, whitened
// by their reading covariance, go into a least-squares system over its 6
// errors, theta, the focal scale, then 3 per marker it sees (in slot order),
// and the residual; the image's errors are eliminated from it by Householder
// reflections (its rows being a few dozen). Normal equations would square the
// condition number: theta and the tracker error have opposite columns in every
// row, and only the prior tells them apart, so the Schur complement subtracts
// numbers 10^4 times larger than the result (1e-12 relative error in the
// covariance, against 1e-14 here and for the dense solve). What is left is theta, the focal scale and 3 per marker: the
// layout of the reduced system of all images, whose normal equations are
// accumulated image by image.
constexpr Eigen::Index kImageErrors = 6;
constexpr Eigen::Index kCommon = 4;  // theta and the focal scale

// Offset of marker slot j in a system whose theta starts at `common`.
Eigen::Index marker_offset(Eigen::Index common, std::size_t j) {
  return common + kCommon + 3 * static_cast<Eigen::Index>(j);
}

struct InformationSystem {
  Eigen::MatrixXd J;  // information of theta, the focal scale and the markers
  Eigen::VectorXd g;  // information vector
  double chi_square{0.0};
};

// Sighting `r`, its marker at slot j, as rows `row`, `row + 1` of an image's system M.
void put_sighting(const SightingRows& r, std::size_t j, Eigen::Index row, Eigen::MatrixXd& M) {
  const Eigen::LLT<Eigen::Matrix2d> reading(r.reading);
  if (reading.info() != Eigen::Success) throw std::runtime_error("reading covariance is not positive definite");
  const auto L = reading.matrixL();
  M.block<2, kImageErrors>(row, 0) = L.solve(r.image_errors);
  M.block<2, 3>(row, kImageErrors) = L.solve(r.H);
  M.block<2, 1>(row, kImageErrors + 3) = L.solve(r.focal_error);
  M.block<2, 3>(row, marker_offset(kImageErrors, j)) = L.solve(r.marker_error);
  M.block<2, 1>(row, M.cols() - 1) = L.solve(r.z);
}

// Sightings [first, last) (one image) added to `all` with the image's errors eliminated.
void add_image(const std::vector<SightingRows>& rows, std::size_t first, std::size_t last, InformationSystem& all) {
  std::vector<int> markers;  // marker of each slot
  std::vector<std::size_t> slot(last - first);
  for (std::size_t k = first; k < last; ++k) {
    const auto it = std::find(markers.begin(), markers.end(), rows[k].marker);
    slot[k - first] = static_cast<std::size_t>(it - markers.begin());
    if (it == markers.end()) markers.push_back(rows[k].marker);
  }
  // The unit priors of the image's errors, then two rows per sighting; the last column is the residual.
  const auto m = static_cast<Eigen::Index>(2 * (last - first));
  const Eigen::Index ny = marker_offset(0, markers.size());
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(kImageErrors + m, kImageErrors + ny + 1);
  M.topLeftCorner<kImageErrors, kImageErrors>().setIdentity();
  for (std::size_t k = first; k < last; ++k) {
    put_sighting(rows[k], slot[k - first], kImageErrors + 2 * static_cast<Eigen::Index>(k - first), M);
  }
  Eigen::VectorXd work(M.cols());
  for (Eigen::Index c = 0; c < kImageErrors; ++c) {
    Eigen::VectorXd essential(M.rows() - c - 1);
    double tau = 0.0;
    double beta = 0.0;
    M.col(c).tail(M.rows() - c).makeHouseholder(essential, tau, beta);
    M.bottomRightCorner(M.rows() - c, M.cols() - c - 1).applyHouseholderOnTheLeft(essential, tau, work.data());
  }
  // Rows below the image's errors: whitened rows of theta, the focal scale and the markers alone.
  const auto Y = M.bottomRightCorner(M.rows() - kImageErrors, ny + 1);
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(ny, ny);
  S.selfadjointView<Eigen::Lower>().rankUpdate(Y.leftCols(ny).transpose());
  S.triangularView<Eigen::StrictlyUpper>() = S.transpose();
  const Eigen::VectorXd s = Y.leftCols(ny).transpose() * Y.col(ny);
  all.chi_square += Y.col(ny).squaredNorm();
  // Scatter: the common block and each marker's 3 go to their places in `all`.
  std::vector<Eigen::Index> local{0}, global{0}, size{kCommon};
  for (std::size_t j = 0; j < markers.size(); ++j) {
    local.push_back(marker_offset(0, j));
    global.push_back(marker_offset(0, static_cast<std::size_t>(markers[j])));
    size.push_back(3);
  }
  for (std::size_t a = 0; a < local.size(); ++a) {
    all.g.segment(global[a], size[a]) += s.segment(local[a], size[a]);
    for (std::size_t b = 0; b < local.size(); ++b) {
      all.J.block(global[a], global[b], size[a], size[b]) += S.block(local[a], local[b], size[a], size[b]);
    }
  }
}

}  // namespace

KnownMarkerRows linearise_known_markers(const CalibrationData& d, const Mat3& C_EK, const SensorNoise& noise) {
  KnownMarkerRows out;
  out.rows.reserve(d.sighting_count());
  std::map<std::uint32_t, int> marker_index;
  for (const auto& im : d.images) {
    bool used = false;
    for (const auto& s : im.sightings) {
      const auto cat = d.catalogue.find(s.marker_id);
      if (cat == d.catalogue.end()) continue;
      SightingRows row = sighting_rows(im, s, cat->second, C_EK, d.camera, noise);
      row.image = out.n_images;
      row.marker = marker_index.emplace(s.marker_id, static_cast<int>(marker_index.size())).first->second;
      out.rows.push_back(row);
      used = true;
    }
    if (used) ++out.n_images;
  }
  if (out.rows.empty()) throw std::runtime_error("no sighting of a catalogued marker");
  out.n_markers = static_cast<int>(marker_index.size());
  return out;
}

WeightedNormalEquations weighted_normal_equations(const KnownMarkerRows& rs) {
  const Eigen::Index n = marker_offset(0, static_cast<std::size_t>(rs.n_markers));
  InformationSystem all{Eigen::MatrixXd::Zero(n, n), Eigen::VectorXd::Zero(n), 0.0};
  for (std::size_t first = 0; first < rs.rows.size();) {
    std::size_t last = first + 1;
    while (last < rs.rows.size() && rs.rows[last].image == rs.rows[first].image) ++last;
    add_image(rs.rows, first, last, all);
    first = last;
  }
  // The markers' and the focal scale's unit priors, then their elimination.
  const Eigen::Index nv = n - 3;
  all.J.bottomRightCorner(nv, nv).diagonal().array() += 1.0;
  const Eigen::LLT<Eigen::MatrixXd> L(all.J.bottomRightCorner(nv, nv));
  if (L.info() != Eigen::Success) throw std::runtime_error("marker information is not positive definite");
  const Eigen::MatrixXd X = L.matrixL().solve(all.J.bottomLeftCorner(nv, 3));
  const Eigen::VectorXd x = L.matrixL().solve(all.g.tail(nv));
  WeightedNormalEquations out;
  out.information = all.J.topLeftCorner<3, 3>() - X.transpose() * X;
  out.b = all.g.head<3>() - X.transpose() * x;
  out.chi_square = all.chi_square - x.squaredNorm();
  out.rows = static_cast<int>(2 * rs.rows.size());
  return out;
}

BatchEstimate lsq_once(const CalibrationData& d) {
  // The paper's form: three rows of (10) per sighting, equal weights.
  Mat3 N = Mat3::Zero();
  Vec3 b = Vec3::Zero();
  for (const auto& im : d.images) {
    for (const auto& s : im.sightings) {
      const auto cat = d.catalogue.find(s.marker_id);
      if (cat == d.catalogue.end()) continue;
      const auto r = known_marker_rows(im.C_JE, d.C_EK_model, s.e_K, im.R_J, cat->second);
      if (!r.ok()) throw std::runtime_error(std::string("known_marker_rows: ") + to_string(r.status));
      N += r.value.H.transpose() * r.value.H;
      b += r.value.H.transpose() * r.value.z;
    }
  }
  BatchEstimate out;
  out.theta = N.ldlt().solve(b);
  out.C_EK = orthonormalize(rot_exp(out.theta) * d.C_EK_model);
  out.covariance = N.inverse();  // in units of the (unmodelled) row variance
  out.iterations = 1;
  out.converged = true;
  return out;
}

BatchEstimate lsq_iterated(const CalibrationData& d, const SensorNoise& noise, int max_iterations,
                           double tolerance_rad) {
  BatchEstimate out;
  out.C_EK = d.C_EK_model;
  for (int it = 0; it < max_iterations; ++it) {
    // The weights are re-evaluated at each iterate: at a 1-deg start the
    // covariance of the tracker errors as seen through C*_EK differs enough from
    // the one at the solution to move theta3 by a third of its sigma.
    const WeightedNormalEquations w = weighted_normal_equations(linearise_known_markers(d, out.C_EK, noise));
    const Vec3 step = w.information.ldlt().solve(w.b);
    out.C_EK = orthonormalize(rot_exp(step) * out.C_EK);
    out.covariance = w.information.inverse();
    out.iterations = it + 1;
    if (step.norm() < tolerance_rad) {
      out.converged = true;
      break;
    }
  }
  out.theta = rot_log(out.C_EK * d.C_EK_model.transpose());
  return out;
}

Mat3 known_marker_bound(const CalibrationData& truth, const Mat3& C_EK_true, const SensorNoise& noise) {
  return weighted_normal_equations(linearise_known_markers(truth, C_EK_true, noise)).information.inverse();
}

}  // namespace calib::ground
