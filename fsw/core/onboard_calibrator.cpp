#include "calib/core/onboard_calibrator.hpp"

#include <cmath>

#include "calib/core/measurement.hpp"
#include "calib/core/rotations.hpp"

namespace calib {

namespace {
using VecS = OnboardCalibrator::Observer::VecN;
using MatS = OnboardCalibrator::Observer::MatN;
using Mat3S = Eigen::Matrix<double, 3, kOnboardStates>;
}  // namespace

Status NuisanceModel::validate() const {
  if (!star_tracker_sigma_rad.allFinite() || !std::isfinite(gps_sigma_m) || !std::isfinite(focal_rel_sigma) ||
      !std::isfinite(catalogue_sigma_m)) {
    return Status::kNonFinite;
  }
  if ((star_tracker_sigma_rad.array() < 0.0).any() || gps_sigma_m < 0.0 || focal_rel_sigma < 0.0 ||
      catalogue_sigma_m < 0.0) {
    return Status::kBadParameter;
  }
  return Status::kOk;
}

bool NuisanceModel::any() const {
  return star_tracker_sigma_rad.squaredNorm() > 0.0 || gps_sigma_m > 0.0 || focal_rel_sigma > 0.0 ||
         catalogue_sigma_m > 0.0;
}

Status OnboardConfig::validate() const {
  Status s = camera.validate();
  if (s != Status::kOk) return s;
  s = observer.validate();
  if (s != Status::kOk) return s;
  s = nuisance.validate();
  if (s != Status::kOk) return s;
  if (!C_EK_model.allFinite() || !P0.allFinite()) return Status::kNonFinite;
  const double orth = (C_EK_model * C_EK_model.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff();
  if (orth > 1e-9 || C_EK_model.determinant() < 0.0) return Status::kBadParameter;
  if (max_iterations < 1 || !(iteration_tolerance_rad >= 0.0) || !(gate_nis >= 0.0)) {
    return Status::kBadParameter;
  }
  Mat3 U;
  Vec3 D;
  s = ud_factorize<3>(P0, U, D);
  if (s != Status::kOk) return s;
  return D.minCoeff() > 0.0 ? Status::kOk : Status::kBadParameter;  // theta must have a prior
}

Status OnboardCalibrator::init(const OnboardConfig& config) {
  const Status s = config.validate();
  if (s != Status::kOk) return s;
  MatS P = MatS::Zero();
  P.block<3, 3>(kThetaIndex, kThetaIndex) = config.P0;
  P(kFocalIndex, kFocalIndex) = config.nuisance.focal_rel_sigma * config.nuisance.focal_rel_sigma;
  // Tracker, GPS and marker states start switched off; an image or a marker renews them.
  Observer obs;
  const Status r = obs.reset(VecS::Zero(), P);
  if (r != Status::kOk) return r;
  config_ = config;
  C_EK_ = config.C_EK_model;
  observer_ = obs;
  counters_ = OnboardCounters{};
  have_image_ = false;
  image_id_ = 0;
  use_clock_ = 0;
  slot_marker_.fill(0);
  slot_last_use_.fill(0);
  initialised_ = true;
  return Status::kOk;
}

Status OnboardCalibrator::reject(Status s) {
  ++counters_.rejected_total;
  ++counters_.rejected[static_cast<int>(s)];
  return s;
}

Vec3 OnboardCalibrator::theta_hat() const { return rot_log(C_EK_ * config_.C_EK_model.transpose()); }

Status OnboardCalibrator::update(const MarkerObservation& obs) {
  if (!initialised_) return reject(Status::kNotInitialised);
  if (!obs.C_JE.allFinite() || !obs.R_J.allFinite() || !obs.r_J.allFinite()) {
    return reject(Status::kNonFinite);
  }
  if ((obs.C_JE * obs.C_JE.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff() > 1e-6) {
    return reject(Status::kBadParameter);
  }
  const Result<Vec3> e_K = line_of_sight(config_.camera, obs.x_m, obs.y_m);
  if (!e_K.ok()) return reject(e_K.status);
  const Result<Vec3> e_J = direction_to_spacecraft(obs.R_J, obs.r_J);
  if (!e_J.ok()) return reject(e_J.status);

  // Everything below works on copies; the calibrator changes only on success.
  Observer prior = observer_;
  const NuisanceModel& nz = config_.nuisance;
  const bool nuisances = nz.any();
  std::array<std::uint32_t, kMaxMarkerSlots> slot_ids = slot_marker_;
  std::array<std::uint32_t, kMaxMarkerSlots> slot_use = slot_last_use_;
  std::uint32_t clock = use_clock_;
  bool recycled = false;
  int slot = -1;
  if (nuisances) {
    if (!have_image_ || obs.image_id != image_id_) {
      Vec6 v;
      v << nz.star_tracker_sigma_rad.cwiseAbs2(), Vec3::Constant(nz.gps_sigma_m * nz.gps_sigma_m);
      const Status s = prior.renew_block<6>(kTrackerIndex, v);
      if (s != Status::kOk) return reject(s);
    }
    if (nz.catalogue_sigma_m > 0.0) {
      for (int k = 0; k < kMaxMarkerSlots; ++k) {
        if (slot_use[k] != 0 && slot_ids[k] == obs.marker_id) slot = k;
      }
      if (slot < 0) {
        // A free slot, else the least recently used one.
        slot = 0;
        for (int k = 1; k < kMaxMarkerSlots; ++k) {
          if (slot_use[k] < slot_use[slot]) slot = k;
        }
        recycled = slot_use[slot] != 0;
        const Status s = prior.renew_block<3>(kMarkerIndex + 3 * slot,
                                              Vec3::Constant(nz.catalogue_sigma_m * nz.catalogue_sigma_m));
        if (s != Status::kOk) return reject(s);
        slot_ids[slot] = obs.marker_id;
      }
      slot_use[slot] = ++clock;
    }
  }

  // Jacobians of the rows with respect to the position errors (GPS +, catalogue -)
  // and the focal-length scale; they do not depend on theta at first order.
  const Vec3 los = obs.R_J - obs.r_J;
  const Mat3 J_pos = (Mat3::Identity() - e_J.value * e_J.value.transpose()) / los.norm();
  const Vec3 p(obs.x_m, obs.y_m, config_.camera.focal_length_m);
  const Vec3 de_K_df = (Mat3::Identity() - e_K.value * e_K.value.transpose()).col(2) / p.norm();

  // Iterated update: delta is the provisional correction of C_EK_, the
  // linearisation point of the next pass; each pass restarts from the prior.
  Vec3 delta = Vec3::Zero();
  Observer trial = prior;
  std::uint32_t iterations = 0;
  bool converged = false;
  for (int it = 0; it < config_.max_iterations; ++it) {
    const Mat3 C_lin = rot_exp(delta) * C_EK_;
    const Result<KnownMarkerRows> rows = known_marker_rows(obs.C_JE, C_lin, e_K.value, obs.R_J, obs.r_J);
    if (!rows.ok()) return reject(rows.status);
    Mat3S H = Mat3S::Zero();
    H.middleCols<3>(kThetaIndex) = rows.value.H;
    if (nuisances) {
      // The tracker error rotates e* exactly as theta does (both live in E).
      H.middleCols<3>(kTrackerIndex) = rows.value.H;
      H.middleCols<3>(kGpsIndex) = J_pos;
      H.col(kFocalIndex) = -(obs.C_JE * C_lin * de_K_df) * config_.camera.focal_length_m;
      if (slot >= 0) H.middleCols<3>(kMarkerIndex + 3 * slot) = -J_pos;
    }
    // y = H x + noise: the rows as measurements of the state, whose theta part
    // has its prior centred at zero (the current C_EK_).
    const Vec3 y = rows.value.z + rows.value.H * delta;
    if (it == 0 && config_.gate_nis > 0.0) {
      // In the plane orthogonal to e*: along e* the residual of two unit vectors
      // is -|z|^2/2, second order, and H has no component there (2 degrees of freedom).
      const Eigen::Matrix<double, 3, 2> B = tangent_basis(rows.value.e_model_J.normalized());
      const Vec2 innovation = B.transpose() * (y - H * prior.state());
      const Eigen::Matrix<double, 2, kOnboardStates> HB = B.transpose() * H;
      const Eigen::Matrix2d S = HB * prior.covariance() * HB.transpose() +
                                config_.observer.alpha * Eigen::Matrix2d::Identity();
      const double nis = innovation.dot(S.ldlt().solve(innovation));
      if (!(nis <= config_.gate_nis)) return reject(Status::kInnovationGate);
    }
    trial = prior;
    for (int r = 0; r < 3; ++r) {
      const Status s = trial.update(H.row(r).transpose(), y(r), config_.observer);
      if (s != Status::kOk) return reject(s);
    }
    ++iterations;
    const double step = (trial.theta() - delta).norm();
    delta = trial.theta();
    if (step <= config_.iteration_tolerance_rad) {
      converged = true;
      break;
    }
  }
  if (!delta.allFinite()) return reject(Status::kNonFinite);

  C_EK_ = orthonormalize(rot_exp(delta) * C_EK_);
  VecS x = trial.state();
  x.segment<3>(kThetaIndex).setZero();
  trial.set_state(x);
  observer_ = trial;
  image_id_ = obs.image_id;
  have_image_ = true;
  slot_marker_ = slot_ids;
  slot_last_use_ = slot_use;
  use_clock_ = clock;
  ++counters_.accepted;
  if (recycled) ++counters_.marker_slots_recycled;
  counters_.last_iterations = iterations;
  if (!converged && config_.max_iterations > 1) ++counters_.unconverged;
  return Status::kOk;
}

}  // namespace calib
