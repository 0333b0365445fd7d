#include "calib/ground/bundle_adjustment.hpp"

#include <ceres/ceres.h>
#include <ceres/normal_prior.h>
#include <ceres/rotation.h>

#include <array>
#include <memory>
#include <stdexcept>
#include <string>

#include "calib/core/measurement.hpp"
#include "calib/core/rotations.hpp"

namespace calib::ground {

namespace {

// Focal-plane centroid of marker m in image i, whitened by the reading sigma.
struct CentroidResidual {
  Mat3 C_KE_model;  // C*_EK^T
  Mat3 C_EJ;        // C_JE(measured)^T
  Vec3 d0;          // R_J(measured) - r_m(initial)
  double f_model;
  double x, y;
  double inv_sigma;

  template <typename T>
  bool operator()(const T* theta, const T* dr, const T* eps, const T* dR, const T* s, T* res) const {
    // Line of sight in J (from the marker to the spacecraft; its length cancels).
    T d[3];
    for (int k = 0; k < 3; ++k) d[k] = T(d0(k)) + dR[k] - dr[k];
    // Into E through the true tracker attitude C_JE = C_JE(meas) rot_exp(eps):
    // C_EJ = rot_exp(-eps) C_JE(meas)^T.
    T a[3];
    for (int k = 0; k < 3; ++k) a[k] = T(C_EJ(k, 0)) * d[0] + T(C_EJ(k, 1)) * d[1] + T(C_EJ(k, 2)) * d[2];
    const T minus_eps[3] = {-eps[0], -eps[1], -eps[2]};
    T b[3];
    ceres::AngleAxisRotatePoint(minus_eps, a, b);
    // Into K: C_KE = C*_EK^T rot_exp(-theta).
    const T minus_theta[3] = {-theta[0], -theta[1], -theta[2]};
    T c[3];
    ceres::AngleAxisRotatePoint(minus_theta, b, c);
    T e[3];
    for (int k = 0; k < 3; ++k) {
      e[k] = T(C_KE_model(k, 0)) * c[0] + T(C_KE_model(k, 1)) * c[1] + T(C_KE_model(k, 2)) * c[2];
    }
    // Pinhole: x = f e_x / e_z, y = f e_y / e_z (project_to_focal_plane).
    const T f = T(f_model) * (T(1.0) + s[0]);
    res[0] = (f * e[0] / e[2] - T(x)) * T(inv_sigma);
    res[1] = (f * e[1] / e[2] - T(y)) * T(inv_sigma);
    return true;
  }
};

ceres::CostFunction* prior(int n, double sigma) {
  ceres::Matrix A = ceres::Matrix::Zero(n, n);
  A.diagonal().setConstant(1.0 / sigma);
  return new ceres::NormalPrior(A, ceres::Vector::Zero(n));
}

ceres::CostFunction* prior3(const Vec3& sigma) {
  ceres::Matrix A = ceres::Matrix::Zero(3, 3);
  for (int k = 0; k < 3; ++k) A(k, k) = 1.0 / sigma(k);
  return new ceres::NormalPrior(A, ceres::Vector::Zero(3));
}

// Every parameter block and the problem over them. Parameter storage never
// moves once blocks are registered.
class Adjustment {
 public:
  Adjustment(const CalibrationData& d, const std::vector<std::uint32_t>& marker_ids,
             const std::map<std::uint32_t, Vec3>& initial_positions, const Vec3& theta0, const SensorNoise& noise,
             bool robust, double huber_scale, double min_image_sigma_m) {
    for (const std::uint32_t m : marker_ids) {
      const auto it = initial_positions.find(m);
      if (it == initial_positions.end()) continue;
      marker_index_.emplace(m, static_cast<int>(marker_ids_.size()));
      marker_ids_.push_back(m);
      r0_.push_back(it->second);
    }
    std::vector<const ImageData*> images;
    for (const auto& im : d.images) {
      for (const auto& s : im.sightings) {
        if (marker_index_.count(s.marker_id)) {
          images.push_back(&im);
          break;
        }
      }
    }
    n_markers_ = marker_ids_.size();
    n_images_ = images.size();
    x_.assign(3 + 3 * n_markers_ + 6 * n_images_ + 1, 0.0);
    for (int k = 0; k < 3; ++k) theta()[k] = theta0(k);

    ceres::Problem::Options po;
    problem_ = std::make_unique<ceres::Problem>(po);
    const double sigma = std::max(noise.image_sigma_m, min_image_sigma_m);
    const Mat3 C_KE_model = d.C_EK_model.transpose();
    for (std::size_t i = 0; i < images.size(); ++i) {
      const ImageData& im = *images[i];
      for (const auto& s : im.sightings) {
        const auto mi = marker_index_.find(s.marker_id);
        if (mi == marker_index_.end()) continue;
        const auto k = static_cast<std::size_t>(mi->second);
        auto* cost = new ceres::AutoDiffCostFunction<CentroidResidual, 2, 3, 3, 3, 3, 1>(new CentroidResidual{
            C_KE_model, im.C_JE.transpose(), im.R_J - r0_[k], d.camera.focal_length_m, s.x_m, s.y_m, 1.0 / sigma});
        ceres::LossFunction* loss = robust ? new ceres::HuberLoss(huber_scale) : nullptr;
        problem_->AddResidualBlock(cost, loss, theta(), dr(k), eps(i), dR(i), focal());
        ++residual_blocks_;
      }
      if ((noise.star_tracker_sigma_rad.array() > 0.0).all()) {
        problem_->AddResidualBlock(prior3(noise.star_tracker_sigma_rad), nullptr, eps(i));
      } else {
        problem_->SetParameterBlockConstant(eps(i));
      }
      if (noise.gps_sigma_m > 0.0) {
        problem_->AddResidualBlock(prior(3, noise.gps_sigma_m), nullptr, dR(i));
      } else {
        problem_->SetParameterBlockConstant(dR(i));
      }
    }
    if (residual_blocks_ == 0) throw std::runtime_error("bundle adjustment: no sighting of the markers used");
    if (noise.focal_rel_sigma > 0.0) {
      problem_->AddResidualBlock(prior(1, noise.focal_rel_sigma), nullptr, focal());
    } else {
      problem_->SetParameterBlockConstant(focal());
    }
  }

  ceres::Problem& problem() { return *problem_; }
  [[nodiscard]] Vec3 theta_vec() const { return Vec3(x_[0], x_[1], x_[2]); }
  [[nodiscard]] std::size_t residual_blocks() const { return residual_blocks_; }
  [[nodiscard]] double focal_scale() const { return x_.back(); }
  [[nodiscard]] std::map<std::uint32_t, Vec3> markers() const {
    std::map<std::uint32_t, Vec3> out;
    for (std::size_t k = 0; k < marker_ids_.size(); ++k) {
      const double* r = x_.data() + 3 + 3 * k;
      out[marker_ids_[k]] = r0_[k] + Vec3(r[0], r[1], r[2]);
    }
    return out;
  }
  // Markers first: the Schur complement eliminates them.
  void order(ceres::Solver::Options& o) {
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (std::size_t k = 0; k < n_markers_; ++k) ordering->AddElementToGroup(dr(k), 0);
    ordering->AddElementToGroup(theta(), 1);
    for (std::size_t i = 0; i < n_images_; ++i) {
      ordering->AddElementToGroup(eps(i), 1);
      ordering->AddElementToGroup(dR(i), 1);
    }
    ordering->AddElementToGroup(focal(), 1);
    o.linear_solver_ordering = ordering;
  }

  // Theta block of the inverse information matrix at the current parameters.
  bool theta_covariance(Mat3& out) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::SPARSE_QR;
    co.num_threads = 1;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> blocks{{theta(), theta()}};
    if (!cov.Compute(blocks, problem_.get())) return false;
    double c[9];
    if (!cov.GetCovarianceBlock(theta(), theta(), c)) return false;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) out(i, j) = c[3 * i + j];  // row-major
    return true;
  }

 private:
  std::vector<std::uint32_t> marker_ids_;
  std::map<std::uint32_t, int> marker_index_;
  std::vector<Vec3> r0_;
  // Every parameter in one buffer, in a fixed order (theta, markers, then per
  // image tracker and GPS errors, focal scale). Ceres keeps parameter blocks in
  // address-ordered sets (the elimination ordering among them): blocks spread
  // over the stack and the heap would be ordered differently in different
  // threads, changing the floating-point summation order of the solve.
  std::vector<double> x_;
  std::size_t n_markers_{0};
  std::size_t n_images_{0};
  double* theta() { return x_.data(); }
  double* dr(std::size_t k) { return x_.data() + 3 + 3 * k; }
  double* eps(std::size_t i) { return x_.data() + 3 + 3 * n_markers_ + 6 * i; }
  double* dR(std::size_t i) { return eps(i) + 3; }
  double* focal() { return x_.data() + x_.size() - 1; }
  std::unique_ptr<ceres::Problem> problem_;
  std::size_t residual_blocks_{0};
};

// Initial marker positions: every sighting's line through the model C*_EK, core triangulate().
std::map<std::uint32_t, Vec3> triangulate_through_model(const CalibrationData& d,
                                                        const std::vector<std::uint32_t>& marker_ids) {
  std::map<std::uint32_t, std::vector<LineOfSight>> lines;
  for (const std::uint32_t m : marker_ids) lines[m];
  for (const auto& im : d.images) {
    for (const auto& s : im.sightings) {
      const auto it = lines.find(s.marker_id);
      if (it == lines.end()) continue;
      const Vec3 e_E = d.C_EK_model * s.e_K;
      it->second.push_back(LineOfSight{im.R_J, im.C_JE * e_E, los_jacobian(im.C_JE, e_E)});
    }
  }
  std::map<std::uint32_t, Vec3> out;
  for (const auto& [m, l] : lines) {
    if (l.size() < 2 || l.size() > static_cast<std::size_t>(kMaxLinesOfSight)) continue;
    const Result<Vec3> r = triangulate(l.data(), static_cast<int>(l.size()));
    if (r.ok()) out[m] = r.value;
  }
  return out;
}

}  // namespace

BundleAdjustmentResult bundle_adjust(const CalibrationData& d, const std::vector<std::uint32_t>& marker_ids,
                                     const SensorNoise& noise, const BundleAdjustmentOptions& opt) {
  const auto initial = triangulate_through_model(d, marker_ids);
  Adjustment adj(d, marker_ids, initial, Vec3::Zero(), noise, opt.robust, opt.huber_scale, opt.min_image_sigma_m);

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  adj.order(so);
  so.num_threads = 1;  // the Monte Carlo parallelises over variants
  so.max_num_iterations = opt.max_iterations;
  so.function_tolerance = 1e-16;
  so.gradient_tolerance = 1e-16;
  so.parameter_tolerance = 1e-14;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &adj.problem(), &summary);

  BundleAdjustmentResult out;
  out.theta = adj.theta_vec();
  out.C_EK = orthonormalize(rot_exp(out.theta) * d.C_EK_model);
  out.theta = rot_log(out.C_EK * d.C_EK_model.transpose());
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  out.iterations = static_cast<int>(summary.iterations.size());
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  out.residual_blocks = adj.residual_blocks();
  out.focal_scale = adj.focal_scale();
  out.markers = adj.markers();
  if (opt.compute_covariance) out.covariance_ok = adj.theta_covariance(out.covariance);
  return out;
}

Mat3 unknown_marker_bound(const CalibrationData& truth, const std::vector<std::uint32_t>& marker_ids,
                          const std::map<std::uint32_t, Vec3>& true_positions, const Mat3& C_EK_true,
                          const SensorNoise& noise, double min_image_sigma_m) {
  const Vec3 theta = rot_log(C_EK_true * truth.C_EK_model.transpose());
  Adjustment adj(truth, marker_ids, true_positions, theta, noise, false, 0.0, min_image_sigma_m);
  Mat3 P;
  if (!adj.theta_covariance(P)) throw std::runtime_error("unknown_marker_bound: information matrix is singular");
  return P;
}

}  // namespace calib::ground
