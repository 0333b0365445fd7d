#include "core/onboard_calibrator.hpp"

#include <cmath>

#include "core/measurement.hpp"
#include "core/rotations.hpp"

namespace calib {

Status OnboardConfig::validate() const {
  Status s = camera.validate();
  if (s != Status::kOk) return s;
  s = observer.validate();
  if (s != Status::kOk) return s;
  if (!C_EK_model.allFinite() || !P0.allFinite()) return Status::kNonFinite;
  const double orth = (C_EK_model * C_EK_model.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff();
  if (orth > 1e-9 || C_EK_model.determinant() < 0.0) return Status::kBadParameter;
  if (max_iterations < 1 || !(iteration_tolerance_rad >= 0.0) || !(gate_nis >= 0.0)) {
    return Status::kBadParameter;
  }
  Mat3 U;
  Vec3 D;
  return ud_factorize(P0, U, D);
}

Status OnboardCalibrator::init(const OnboardConfig& config) {
  const Status s = config.validate();
  if (s != Status::kOk) return s;
  config_ = config;
  C_EK_ = config.C_EK_model;
  counters_ = OnboardCounters{};
  const Status r = observer_.reset(Vec3::Zero(), config.P0);
  if (r != Status::kOk) return r;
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

  // Iterated update: delta is the provisional correction of C_EK_, the
  // linearisation point of the next pass; each pass restarts from the prior.
  Vec3 delta = Vec3::Zero();
  FuzzyObserver trial = observer_;
  std::uint32_t iterations = 0;
  bool converged = false;
  for (int it = 0; it < config_.max_iterations; ++it) {
    const Mat3 C_lin = rot_exp(delta) * C_EK_;
    const Result<KnownMarkerRows> rows = known_marker_rows(obs.C_JE, C_lin, e_K.value, obs.R_J, obs.r_J);
    if (!rows.ok()) return reject(rows.status);
    if (it == 0 && config_.gate_nis > 0.0) {
      const Mat3 S = rows.value.H * observer_.covariance() * rows.value.H.transpose() +
                     config_.observer.alpha * Mat3::Identity();
      const double nis = rows.value.z.dot(S.ldlt().solve(rows.value.z));
      if (!(nis <= config_.gate_nis)) return reject(Status::kInnovationGate);
    }
    // y = H delta_true + noise: the rows as measurements of delta, whose prior is
    // centred at zero (the current C_EK_).
    const Vec3 y = rows.value.z + rows.value.H * delta;
    trial = observer_;
    for (int r = 0; r < 3; ++r) {
      const Status s = trial.update(rows.value.H.row(r).transpose(), y(r), config_.observer);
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
  trial.set_theta(Vec3::Zero());
  observer_ = trial;
  ++counters_.accepted;
  counters_.last_iterations = iterations;
  if (!converged && config_.max_iterations > 1) ++counters_.unconverged;
  return Status::kOk;
}

}  // namespace calib
