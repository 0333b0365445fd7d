#include "calib/ground/known_marker_lsq.hpp"

#include <Eigen/Cholesky>
#include <map>
#include <stdexcept>
#include <vector>

#include "calib/core/measurement.hpp"
#include "calib/core/rotations.hpp"

namespace calib::ground {

namespace {

// One catalogued sighting: its two rows and their sensitivities to the shared errors.
struct Row {
  int image;
  int marker;
  Eigen::Matrix<double, 2, 1> z;
  Eigen::Matrix<double, 2, 3> H;
  KnownMarkerSensitivities<2> sens;
};

struct Rows {
  std::vector<Row> rows;
  int n_images{0};   // images with at least one catalogued sighting
  int n_markers{0};  // catalogued markers seen
};

Row sighting_rows(const ImageData& im, const Sighting& s, const Vec3& r_J, const Mat3& C_EK,
                  const CameraModel& camera) {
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
  Row row;
  row.z = B.transpose() * r.value.z;
  row.H = B.transpose() * r.value.H;
  row.sens = sens.value;
  return row;
}

Rows catalogued_rows(const CalibrationData& d, const Mat3& C_EK) {
  Rows out;
  std::map<std::uint32_t, int> marker_index;
  for (const auto& im : d.images) {
    bool used = false;
    for (const auto& s : im.sightings) {
      const auto cat = d.catalogue.find(s.marker_id);
      if (cat == d.catalogue.end()) continue;
      Row row = sighting_rows(im, s, cat->second, C_EK, d.camera);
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

// R = A A^T + block-diagonal reading error, A holding the sigma-scaled
// sensitivities to the errors shared between rows.
Eigen::MatrixXd sensor_covariance(const Rows& rs, const SensorNoise& noise) {
  const auto n = static_cast<Eigen::Index>(2 * rs.rows.size());
  const Eigen::Index n_images = rs.n_images;
  const Eigen::Index cols = 6 * n_images + 3 * Eigen::Index{rs.n_markers} + 1;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, cols);
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(n, n);
  for (std::size_t k = 0; k < rs.rows.size(); ++k) {
    const KnownMarkerSensitivities<2>& s = rs.rows[k].sens;
    const auto i = static_cast<Eigen::Index>(2 * k);
    const Eigen::Index image = 6 * Eigen::Index{rs.rows[k].image};
    A.block<2, 3>(i, image) = s.tracker * noise.star_tracker_sigma_rad.asDiagonal();
    A.block<2, 3>(i, image + 3) = s.spacecraft * noise.gps_sigma_m;
    A.block<2, 3>(i, 6 * n_images + 3 * rs.rows[k].marker) = s.marker * noise.catalogue_sigma_m;
    A.block<2, 1>(i, cols - 1) = s.focal_scale * noise.focal_rel_sigma;
    R.block<2, 2>(i, i) = s.centroid * s.centroid.transpose() * (noise.image_sigma_m * noise.image_sigma_m);
  }
  R.noalias() += A * A.transpose();
  // A floor of (1e-12 rad)^2 keeps R invertible in noise-free test scenarios;
  // real sensor variances are ~1e-11 and above.
  R.diagonal().array() += 1e-24;
  return R;
}

}  // namespace

LinearSystem linearise_known_markers(const CalibrationData& d, const Mat3& C_EK, const SensorNoise& noise,
                                     bool with_covariance) {
  const Rows rs = catalogued_rows(d, C_EK);
  const auto n = static_cast<Eigen::Index>(2 * rs.rows.size());
  LinearSystem sys;
  sys.z.resize(n);
  sys.H.resize(n, 3);
  for (std::size_t k = 0; k < rs.rows.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(2 * k);
    sys.z.segment<2>(i) = rs.rows[k].z;
    sys.H.middleRows<2>(i) = rs.rows[k].H;
  }
  if (with_covariance) sys.R = sensor_covariance(rs, noise);
  return sys;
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
    const LinearSystem sys = linearise_known_markers(d, out.C_EK, noise, true);
    const Eigen::LLT<Eigen::MatrixXd> llt(sys.R);
    if (llt.info() != Eigen::Success) throw std::runtime_error("sensor covariance is not positive definite");
    const Eigen::MatrixXd Hw = llt.matrixL().solve(sys.H);
    const Eigen::VectorXd zw = llt.matrixL().solve(sys.z);
    const Mat3 N = Hw.transpose() * Hw;
    const Vec3 step = N.ldlt().solve(Hw.transpose() * zw);
    out.C_EK = orthonormalize(rot_exp(step) * out.C_EK);
    out.covariance = N.inverse();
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
  const LinearSystem sys = linearise_known_markers(truth, C_EK_true, noise, true);
  const Eigen::LLT<Eigen::MatrixXd> llt(sys.R);
  if (llt.info() != Eigen::Success) throw std::runtime_error("sensor covariance is not positive definite");
  const Eigen::MatrixXd Hw = llt.matrixL().solve(sys.H);
  return Mat3(Hw.transpose() * Hw).inverse();
}

}  // namespace calib::ground
