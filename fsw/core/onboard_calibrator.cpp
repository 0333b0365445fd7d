#include "calib/core/onboard_calibrator.hpp"

#include <cmath>

#include "calib/core/measurement.hpp"
#include "calib/core/rotations.hpp"

namespace calib {

namespace {
using VecS = OnboardCalibrator::Observer::VecN;
using MatS = OnboardCalibrator::Observer::MatN;
using Slots = std::array<std::uint32_t, kMaxMarkerSlots>;

// The checks of one observation before any state is touched; e_K is its line of sight.
Status check_observation(const MarkerObservation& obs, const CameraModel& camera, Vec3& e_K) {
  if (!obs.C_JE.allFinite() || !obs.R_J.allFinite() || !obs.r_J.allFinite()) return Status::kNonFinite;
  if ((obs.C_JE * obs.C_JE.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff() > 1e-6) {
    return Status::kBadParameter;
  }
  const Result<Vec3> los = line_of_sight(camera, obs.x_m, obs.y_m);
  if (!los.ok()) return los.status;
  const Result<Vec3> e_J = direction_to_spacecraft(obs.R_J, obs.r_J);
  if (!e_J.ok()) return e_J.status;
  e_K = los.value;
  return Status::kOk;
}

// The slot of the first n that holds marker_id's catalogue error, -1 if none (last_use 0 = free).
int find_slot(const Slots& marker, const Slots& last_use, int n, std::uint32_t marker_id) {
  int slot = -1;
  for (int k = 0; k < n; ++k) {
    if (last_use[k] != 0 && marker[k] == marker_id) slot = k;
  }
  return slot;
}

// A free slot of the first n, else the least recently used one.
int least_recently_used(const Slots& last_use, int n) {
  int slot = 0;
  for (int k = 1; k < n; ++k) {
    if (last_use[k] < last_use[slot]) slot = k;
  }
  return slot;
}

// The rows y = H x + noise of one marker, projected on the columns of B
// (E3: the three rows of (11); tangent_basis(e*): the two in the plane
// orthogonal to e*). H is stored transposed, one contiguous column per row.
template <int R>
struct StateRows {
  Eigen::Matrix<double, kOnboardStates, R> Ht;
  Eigen::Matrix<double, R, 1> y;
};

// The linearisation of one pass: the rows of (11) at C_lin and what the
// nuisance columns need (their meaning and signs: measurement.hpp).
struct Linearisation {
  const MarkerObservation& obs;
  const Vec3& e_K;
  Mat3 C_lin;
  KnownMarkerRows rows;
  Vec3 y;                  // z + H delta: the rows of (11) as measurements of the state
  double focal_length_m;
  bool nuisances;
  int slot;                // the marker's catalogue-error slot, -1 = none
  const MotionJacobian* J;  // J(t) of the motion states, nullptr = none
};

template <int R>
Status state_rows(const Eigen::Matrix<double, 3, R>& B, const Linearisation& l, StateRows<R>& out) {
  out.Ht.setZero();
  out.Ht.template middleRows<3>(kThetaIndex) = (B.transpose() * l.rows.H).transpose();
  out.y = B.transpose() * l.y;
  if (l.J != nullptr) {
    const Eigen::Matrix<double, R, 3> BtH = B.transpose() * l.rows.H;
    out.Ht.template middleRows<kMotionStates>(kMotionIndex) = motion_rows<R>(BtH, *l.J).transpose();
  }
  if (!l.nuisances) return Status::kOk;
  const Vec3 p_K(l.obs.x_m, l.obs.y_m, l.focal_length_m);
  const Result<KnownMarkerSensitivities<R>> sens =
      known_marker_sensitivities<R>(B, l.obs.C_JE, l.C_lin, l.e_K, p_K, l.obs.R_J, l.obs.r_J);
  if (!sens.ok()) return sens.status;
  out.Ht.template middleRows<3>(kTrackerIndex) = sens.value.tracker.transpose();
  out.Ht.template middleRows<3>(kGpsIndex) = sens.value.spacecraft.transpose();
  out.Ht.row(kFocalIndex) = sens.value.focal_scale.transpose();
  if (l.slot >= 0) out.Ht.template middleRows<3>(kMarkerIndex + 3 * l.slot) = sens.value.marker.transpose();
  return Status::kOk;
}

// Processes the rows one scalar at a time (eq. 9). nis, if given, receives
// the sum of the rows' z^2 / (alpha + h^T P- h).
template <int R>
Status process_rows(const StateRows<R>& rows, const FuzzyObserverParams& params, OnboardCalibrator::Observer& trial,
                    double* nis = nullptr) {
  double sum = 0.0;
  for (int r = 0; r < R; ++r) {
    double term = 0.0;
    const Status s = trial.update(rows.Ht.col(r), rows.y(r), params, nis != nullptr ? &term : nullptr);
    if (s != Status::kOk) return s;
    sum += term;
  }
  if (nis != nullptr) *nis = sum;
  return Status::kOk;
}

// The innovation gate's quantity: the normalised innovation squared of the
// tangent rows against the prior, z^T S^-1 z with S = H P- H^T + alpha I (2
// degrees of freedom: along e* the residual of two unit vectors is -|z|^2/2,
// second order, and H has no component there, so the tangent rows carry all
// of it). The rows' noise is independent (alpha I), so processing them in
// turn without inflation (W = 0) gives it as the sum of their z^2 / a at no
// cost beyond the update itself; trial (a copy of the prior on entry) ends as
// the prior updated by the two rows, which is the pass's result when W = 0.
Status tangent_nis(const StateRows<2>& tangent, const FuzzyObserverParams& params, OnboardCalibrator::Observer& trial,
                   double& nis) {
  FuzzyObserverParams no_inflation = params;
  no_inflation.W = Vec3::Zero();
  return process_rows<2>(tangent, no_inflation, trial, &nis);
}

// The rows of one pass, linearised at C_lin = rot_exp(delta) C_EK (delta: the
// correction of theta0 and, with motion states, J(t) m; docs/tracking.md
// section 2): the two tangent rows, and the three rows of (11) if `three`.
// One implementation for the update's passes and for innovation_nis().
Status pass_rows(const OnboardConfig& c, const Mat3& C_EK, const MarkerObservation& obs, const Vec3& e_K, int slot,
                 const MotionJacobian* J, const Vec3& delta, StateRows<2>& tangent, StateRows<3>* three) {
  const Mat3 C_lin = rot_exp(delta) * C_EK;
  const Result<KnownMarkerRows> rows = known_marker_rows(obs.C_JE, C_lin, e_K, obs.R_J, obs.r_J);
  if (!rows.ok()) return rows.status;
  // The theta part of the state has its prior centred at zero (the current C_EK).
  const Linearisation l{obs, e_K, C_lin, rows.value, rows.value.z + rows.value.H * delta, c.camera.focal_length_m,
                        c.nuisance.any(), slot, J};
  const Status s = state_rows<2>(tangent_basis(rows.value.e_model_J.normalized()), l, tangent);
  if (s != Status::kOk || three == nullptr) return s;
  return state_rows<3>(Mat3::Identity(), l, *three);
}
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

Status MotionModel::validate() const {
  if (!std::isfinite(period_s) || !std::isfinite(t_ref_s) || !std::isfinite(harmonic_sigma_rad) ||
      !std::isfinite(rate_sigma_rad_per_s)) {
    return Status::kNonFinite;
  }
  if (harmonics < 0 || harmonics > kMaxMotionHarmonics || harmonic_sigma_rad < 0.0 || rate_sigma_rad_per_s < 0.0) {
    return Status::kBadParameter;
  }
  // J(t) divides by the period even for the rate alone (its harmonic columns then meet zero variance).
  return on() && !(period_s > 0.0) ? Status::kBadParameter : Status::kOk;
}

MotionStates MotionModel::prior_variance() const {
  MotionStates v = MotionStates::Zero();
  v.head<3>().setConstant(rate_sigma_rad_per_s * rate_sigma_rad_per_s);
  v.segment(3, 6 * harmonics).setConstant(harmonic_sigma_rad * harmonic_sigma_rad);  // cos k, sin k for k <= harmonics
  return v;
}

Status OnboardConfig::validate() const {
  Status s = camera.validate();
  if (s != Status::kOk) return s;
  s = observer.validate();
  if (s != Status::kOk) return s;
  s = nuisance.validate();
  if (s != Status::kOk) return s;
  s = motion.validate();
  if (s != Status::kOk) return s;
  if (!C_EK_model.allFinite() || !P0.allFinite()) return Status::kNonFinite;
  const double orth = (C_EK_model * C_EK_model.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff();
  if (orth > 1e-9 || C_EK_model.determinant() < 0.0) return Status::kBadParameter;
  if (max_iterations < 1 || !(iteration_tolerance_rad >= 0.0) || !(gate_nis >= 0.0)) {
    return Status::kBadParameter;
  }
  if (!theta_random_walk.allFinite()) return Status::kNonFinite;
  if ((theta_random_walk.array() < 0.0).any()) return Status::kBadParameter;
  Mat3 U;
  Vec3 D;
  s = ud_factorize<3>(P0, U, D);
  if (s != Status::kOk) return s;
  return D.minCoeff() > 0.0 ? Status::kOk : Status::kBadParameter;  // theta must have a prior
}

Status OnboardCalibrator::init(const OnboardConfig& config) {
  const Status s = config.validate();
  if (s != Status::kOk) return s;
  // Tracker, GPS and marker states start switched off; an image or a marker
  // renews them. Built in place (validate() has checked P0): no 58 x 58 temporary
  // on the stack.
  observer_.clear();
  Status r = observer_.add_block<3>(kThetaIndex, config.P0);
  if (r == Status::kOk && config.nuisance.focal_rel_sigma > 0.0) {
    const double var = config.nuisance.focal_rel_sigma * config.nuisance.focal_rel_sigma;
    r = observer_.add_block<1>(kFocalIndex, Eigen::Matrix<double, 1, 1>::Constant(var));
  }
  if (r == Status::kOk && config.motion.on()) {
    // Last in the layout, in the place of the last marker slots: every state is in use (docs/tracking.md section 2).
    const MotionStates var = config.motion.prior_variance();
    r = observer_.add_block<kMotionStates>(kMotionIndex, Eigen::Matrix<double, kMotionStates, kMotionStates>(var.asDiagonal()));
  }
  if (r != Status::kOk) return r;  // not reached: validate() accepted P0 and the sigmas
  config_ = config;
  C_EK_ = config.C_EK_model;
  counters_ = OnboardCounters{};
  have_image_ = false;
  image_id_ = 0;
  use_clock_ = 0;
  slot_marker_.fill(0);
  slot_last_use_.fill(0);
  last_t_s_ = 0.0;
  have_time_ = false;
  initialised_ = true;
  return Status::kOk;
}

Status OnboardCalibrator::reject(Status s) {
  ++counters_.rejected_total;
  ++counters_.rejected[static_cast<int>(s)];
  return s;
}

Vec3 OnboardCalibrator::theta_hat() const { return rot_log(C_EK() * config_.C_EK_model.transpose()); }

Mat3 OnboardCalibrator::C_EK() const {
  if (!config_.motion.on()) return C_EK_;
  return orthonormalize(motion_C_EK(C_EK_, motion_jacobian(config_.motion, last_t_s_), motion()));
}

Mat3 OnboardCalibrator::covariance() const {
  if (!config_.motion.on()) return observer_.theta_covariance();
  return observer_.projected_covariance<3>(theta_at_selector(motion_jacobian(config_.motion, last_t_s_)));
}

Status OnboardCalibrator::update(const MarkerObservation& obs) { return apply(obs, true); }

// The copies one update works on (the scratch members, so that no 27 kB
// observer is constructed per update): the observer with the time update and
// this observation's nuisance blocks renewed, and the slot bookkeeping.
Status OnboardCalibrator::prepare(const MarkerObservation& obs, Vec3& e_K, Draft& d) const {
  const Status s = check_observation(obs, config_.camera, e_K);
  if (s != Status::kOk) return s;
  d.prior = observer_;
  d.slot_marker = slot_marker_;
  d.slot_last_use = slot_last_use_;
  d.use_clock = use_clock_;
  d.slot = -1;
  d.recycled = false;
  if (config_.motion.on()) {
    if (!std::isfinite(obs.t_s)) return Status::kNonFinite;
    d.J = motion_jacobian(config_.motion, obs.t_s);
  }
  const Status t = time_update(obs, d.prior);
  if (t != Status::kOk) return t;
  return renew_nuisances(obs, d);
}

// live: a call of update() (gated, counted); else a step of rebuild() (neither).
Status OnboardCalibrator::apply(const MarkerObservation& obs, bool live) {
  if (!initialised_) return live ? reject(Status::kNotInitialised) : Status::kNotInitialised;
  Vec3 e_K;
  Draft& draft = scratch_draft_;
  Status s = prepare(obs, e_K, draft);
  draft.gate = live;
  Passes passes;
  if (s == Status::kOk) s = iterate(obs, e_K, draft, scratch_trial_, passes);
  if (s != Status::kOk) return live ? reject(s) : s;
  commit(obs, draft, scratch_trial_, passes, live);
  return Status::kOk;
}

Status OnboardCalibrator::rebuild(const MarkerObservation* const* obs, int n) {
  if (!initialised_) return Status::kNotInitialised;
  if (n < 0 || (obs == nullptr && n > 0)) return Status::kBadParameter;
  const OnboardCounters kept = counters_;
  const Status s = init(config_);  // the state before the first update (config_ was validated by init)
  counters_ = kept;
  if (s != Status::kOk) return s;
  for (int i = 0; i < n; ++i) {
    const Status a = apply(*obs[i], false);
    if (a != Status::kOk) return a;
  }
  ++counters_.rebuilds;
  return Status::kOk;
}

Status OnboardCalibrator::innovation_nis(const MarkerObservation& obs, double& nis) {
  if (!initialised_) return Status::kNotInitialised;
  Vec3 e_K;
  Draft& d = scratch_draft_;
  const Status s = prepare(obs, e_K, d);
  if (s != Status::kOk) return s;
  // As the gate does it: the first pass's tangent rows, at the prior's linearisation point.
  StateRows<2> tangent;
  const Status t = pass_rows(config_, C_EK_, obs, e_K, d.slot, config_.motion.on() ? &d.J : nullptr,
                             linearisation_point(d), tangent, nullptr);
  if (t != Status::kOk) return t;
  scratch_trial_ = d.prior;
  const Status g = tangent_nis(tangent, config_.observer, scratch_trial_, nis);
  if (g != Status::kOk) return g;
  return std::isfinite(nis) ? Status::kOk : Status::kNonFinite;
}

Status OnboardCalibrator::time_update(const MarkerObservation& obs, Observer& prior) const {
  // theta moved as a random walk since the last accepted marker: its variance
  // grows by rate * dt (docs/tracking.md). Markers come in exposure order; an
  // earlier time (a late centroid) adds nothing rather than removing variance.
  if ((config_.theta_random_walk.array() == 0.0).all()) return Status::kOk;  // constant theta: as the paper
  if (!std::isfinite(obs.t_s)) return Status::kNonFinite;
  if (!have_time_) return Status::kOk;
  const double dt = obs.t_s - last_t_s_;
  if (!(dt > 0.0)) return Status::kOk;
  return prior.add_process_noise(config_.theta_random_walk * dt);
}

Status OnboardCalibrator::renew_nuisances(const MarkerObservation& obs, Draft& d) const {
  const NuisanceModel& nz = config_.nuisance;
  if (!nz.any()) return Status::kOk;
  if (!have_image_ || obs.image_id != image_id_) {
    // A new image: fresh tracker and GPS errors.
    Vec6 v;
    v << nz.star_tracker_sigma_rad.cwiseAbs2(), Vec3::Constant(nz.gps_sigma_m * nz.gps_sigma_m);
    const Status s = d.prior.renew_block<6>(kTrackerIndex, v);
    if (s != Status::kOk) return s;
  }
  return nz.catalogue_sigma_m > 0.0 ? take_marker_slot(obs.marker_id, d) : Status::kOk;
}

Status OnboardCalibrator::take_marker_slot(std::uint32_t marker_id, Draft& d) const {
  d.slot = find_slot(d.slot_marker, d.slot_last_use, marker_slots(), marker_id);
  if (d.slot < 0) {
    // A marker not in view so far: a fresh catalogue error in a free or the least recently used slot.
    const int k = least_recently_used(d.slot_last_use, marker_slots());
    const double sigma = config_.nuisance.catalogue_sigma_m;
    const Status s = d.prior.renew_block<3>(kMarkerIndex + 3 * k, Vec3::Constant(sigma * sigma));
    if (s != Status::kOk) return s;
    d.recycled = d.slot_last_use[k] != 0;
    d.slot_marker[k] = marker_id;
    d.slot = k;
  }
  d.slot_last_use[d.slot] = ++d.use_clock;
  return Status::kOk;
}

Status OnboardCalibrator::iterate(const MarkerObservation& obs, const Vec3& e_K, const Draft& d, Observer& trial,
                                  Passes& out) const {
  // Iterated update: lin is the provisional correction of C_EK(t) (theta0's
  // and, with motion states, J(t) m's), the linearisation point of the next
  // pass; each pass restarts from the prior.
  const bool motion = config_.motion.on();
  Vec3 lin = linearisation_point(d);
  for (int it = 0; it < config_.max_iterations; ++it) {
    const Status s = pass(obs, e_K, d, lin, it == 0, trial);
    if (s != Status::kOk) return s;
    ++out.iterations;
    const Vec3 next = motion ? Vec3(trial.theta() + d.J * trial.state().segment<kMotionStates>(kMotionIndex))
                             : trial.theta();
    const double step = (next - lin).norm();
    lin = next;
    if (step <= config_.iteration_tolerance_rad) {
      out.converged = true;
      break;
    }
  }
  if (!lin.allFinite()) return Status::kNonFinite;
  out.delta = motion ? trial.theta() : lin;  // the motion states stay in the observer
  return Status::kOk;
}

Status OnboardCalibrator::pass(const MarkerObservation& obs, const Vec3& e_K, const Draft& d, const Vec3& delta,
                               bool first, Observer& trial) const {
  // With W = 0 the two tangent rows give the same update as the three rows of
  // (11) (the noise alpha I is isotropic) for two thirds of the work. The
  // paper's inflation acts row by row, so with W > 0 its three rows are kept.
  const bool paper_rows = !(config_.observer.W.array() == 0.0).all();
  StateRows<2> tangent;
  StateRows<3> three;
  const Status s = pass_rows(config_, C_EK_, obs, e_K, d.slot, config_.motion.on() ? &d.J : nullptr, delta, tangent,
                             paper_rows ? &three : nullptr);
  if (s != Status::kOk) return s;
  trial = d.prior;
  if (first && d.gate && config_.gate_nis > 0.0) {
    double nis = 0.0;
    const Status g = tangent_nis(tangent, config_.observer, trial, nis);
    if (g != Status::kOk) return g;
    if (!(nis <= config_.gate_nis)) return Status::kInnovationGate;
    if (!paper_rows) return Status::kOk;  // W = 0: the gate's processing was this pass's update
    trial = d.prior;
  }
  if (!paper_rows) return process_rows<2>(tangent, config_.observer, trial);
  return process_rows<3>(three, config_.observer, trial);
}

// The first pass starts at the prior: theta0's correction zero (the prior is
// centred at the current C_EK_) and, with motion states, J(t) m.
Vec3 OnboardCalibrator::linearisation_point(const Draft& d) const {
  if (!config_.motion.on()) return Vec3::Zero();
  return d.J * d.prior.state().segment<kMotionStates>(kMotionIndex);
}

void OnboardCalibrator::commit(const MarkerObservation& obs, const Draft& d, Observer& trial, const Passes& p,
                               bool live) {
  C_EK_ = orthonormalize(rot_exp(p.delta) * C_EK_);
  // The correction is applied: the error state of theta is zero again.
  VecS x = trial.state();
  x.segment<3>(kThetaIndex).setZero();
  trial.set_state(x);
  observer_ = trial;
  image_id_ = obs.image_id;
  have_image_ = true;
  if (!have_time_ || obs.t_s > last_t_s_) last_t_s_ = obs.t_s;
  have_time_ = true;
  slot_marker_ = d.slot_marker;
  slot_last_use_ = d.slot_last_use;
  use_clock_ = d.use_clock;
  if (!live) return;
  ++counters_.accepted;
  if (d.recycled) ++counters_.marker_slots_recycled;
  counters_.last_iterations = p.iterations;
  if (!p.converged && config_.max_iterations > 1) ++counters_.unconverged;
}

}  // namespace calib
