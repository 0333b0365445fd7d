#include "calib/task/calibration_task.hpp"

#include <algorithm>
#include <cmath>

#include "calib/core/camera.hpp"
#include "calib/core/rotations.hpp"
#include "calib/task/state_archive.hpp"

namespace calib {

namespace {

// Processing order of centroids: exposure time, then image id, then marker id.
// Returns <0, 0, >0.
int compare_keys(const MarkerCentroid& a, const MarkerCentroid& b) {
  if (a.t_exposure_s != b.t_exposure_s) return a.t_exposure_s < b.t_exposure_s ? -1 : 1;
  if (a.image_id != b.image_id) return a.image_id < b.image_id ? -1 : 1;
  if (a.marker_id != b.marker_id) return a.marker_id < b.marker_id ? -1 : 1;
  return 0;
}

bool finite_eop(const EarthOrientationParams& e) {
  return std::isfinite(e.epoch_jd_utc) && std::isfinite(e.tai_minus_utc_s) &&
         std::isfinite(e.ut1_minus_utc_s) && std::isfinite(e.xp_rad) && std::isfinite(e.yp_rad);
}

}  // namespace

Status TaskConfig::validate() const {
  Status s = onboard.validate();
  if (s != Status::kOk) return s;
  if (!finite_eop(eop) || !std::isfinite(max_wait_s) || !std::isfinite(max_lead_s) || !std::isfinite(gps_max_jump_m) ||
      !std::isfinite(precession_nutation_hold_s)) {
    return Status::kNonFinite;
  }
  if (!std::isfinite(pair_check.gate)) return Status::kNonFinite;
  const Status ps = pair_check.noise.validate();
  if (ps != Status::kOk) return ps;
  if (num_trackers < 1 || num_trackers > kMaxTrackers || max_wait_s < 0.0 || !(max_lead_s > 0.0) ||
      gps_max_jump_m < 0.0 || precession_nutation_hold_s < 0.0 || precession_nutation_hold_s > 3600.0 ||
      pair_check.gate < 0.0 || pair_check.gate > kMaxPairGate || recovery.gated_markers < 0 ||
      recovery.gated_markers > kMaxGatedMarkers) {
    return Status::kBadParameter;
  }
  return interpolation.validate();
}

std::size_t CalibrationTask::state_size() const {
  StateWriter counter(nullptr, 0);
  counter(*this);
  return counter.size();
}

std::size_t CalibrationTask::save_state(std::uint8_t* out, std::size_t capacity) const {
  StateWriter w(out, capacity);
  w(*this);
  return w.ok() ? w.size() : 0;
}

Status CalibrationTask::restore_state(const std::uint8_t* in, std::size_t size) {
  bool ok = in != nullptr && size == state_size();
  if (ok) {
    StateReader r(in, size);
    r(*this);
    ok = r.ok();
  }
  if (!ok) forget_state();
  return ok ? Status::kOk : Status::kBadParameter;
}

void CalibrationTask::forget_state() {
  // What is left of a refused image is not trusted: back to before init().
  initialised_ = false;
  for (auto& tracker : trackers_) tracker.clear();
  gps_.clear();
  n_pending_ = 0;
  n_catalogue_ = 0;
  estimate_ = CalibrationEstimate{};
  health_ = TaskHealth{};
  clear_recovery_log();
}

void CalibrationTask::clear_recovery_log() {
  // In place (the log is 23 kB); the whole array, so that the state image
  // after init() does not depend on an earlier run.
  recovery_.entries.fill(RecoveryEntry{});
  recovery_.n = 0;
  recovery_.n_applied = 0;
  recovery_.updates = 0;
  recovery_.overflowed = false;
}

Status CalibrationTask::init(const TaskConfig& config) {
  const Status s = config.validate();
  if (s != Status::kOk) return s;
  // In place (no 80 kB calibrator on the stack): init() validates before it
  // changes anything, so a refused configuration leaves the task as it was.
  const Status cs = calibrator_.init(config.onboard);
  if (cs != Status::kOk) return cs;

  config_ = config;
  order_ = PerInput<InputOrder>{};
  for (auto& tracker : trackers_) tracker.clear();
  gps_.clear();
  have_gps_anchor_ = false;
  n_pending_ = 0;
  last_resolved_ = MarkerCentroid{};
  have_resolved_ = false;
  n_catalogue_ = 0;
  have_cji_ = false;
  have_q_ = false;
  have_tick_ = false;
  have_next_tick_ = false;
  new_estimate_ = false;
  clear_recovery_log();

  estimate_ = CalibrationEstimate{};
  estimate_.theta_hat = calibrator_.theta_hat();
  estimate_.C_EK = calibrator_.C_EK();
  estimate_.P = calibrator_.covariance();

  health_ = TaskHealth{};
  health_.state = TaskState::kAwaitingCatalogue;
  initialised_ = true;
  refresh_levels();
  return Status::kOk;
}

Status CalibrationTask::load_catalogue(const CatalogueEntry* entries, int n) {
  if (!initialised_) return Status::kNotInitialised;
  if (n < 0 || n > kMaxCatalogueEntries || (entries == nullptr && n > 0)) {
    return Status::kBadParameter;
  }
  for (int i = 0; i < n; ++i) {
    if (!entries[i].r_J.allFinite()) return Status::kNonFinite;
    for (int j = 0; j < i; ++j) {
      if (entries[j].marker_id == entries[i].marker_id) return Status::kBadParameter;
    }
  }
  // Insertion sort by id (configuration time, n <= kMaxCatalogueEntries).
  for (int i = 0; i < n; ++i) {
    int j = i;
    while (j > 0 && catalogue_[j - 1].marker_id > entries[i].marker_id) {
      catalogue_[j] = catalogue_[j - 1];
      --j;
    }
    catalogue_[j] = entries[i];
  }
  n_catalogue_ = n;
  health_.state = n > 0 ? TaskState::kRunning : TaskState::kAwaitingCatalogue;
  refresh_levels();
  return Status::kOk;
}

const CatalogueEntry* CalibrationTask::find_marker(std::uint32_t id) const {
  int lo = 0;
  int hi = n_catalogue_;
  while (lo < hi) {
    const int mid = lo + (hi - lo) / 2;
    if (catalogue_[mid].marker_id < id) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  return (lo < n_catalogue_ && catalogue_[lo].marker_id == id) ? &catalogue_[lo] : nullptr;
}

TaskRejectReason CalibrationTask::reject(InputCounters& c, TaskRejectReason r) {
  ++c.rejected_total;
  ++c.rejected[static_cast<int>(r)];
  return r;
}

bool CalibrationTask::too_far_ahead(double t) const {
  return have_next_tick_ && t - next_tick_s_ > config_.max_lead_s;
}

void CalibrationTask::begin_tick(double tick_s) {
  next_tick_s_ = tick_s;
  have_next_tick_ = std::isfinite(tick_s);
}

TaskRejectReason CalibrationTask::check(const StarTrackerSample& s) const {
  if (!std::isfinite(s.t_s) || !s.q_IE.coeffs().allFinite()) return TaskRejectReason::kNonFinite;
  if (std::abs(s.q_IE.coeffs().norm() - 1.0) > kQuaternionNormTolerance) return TaskRejectReason::kNonUnitQuaternion;
  if (s.tracker_id >= config_.num_trackers) return TaskRejectReason::kBadTrackerId;
  return TaskRejectReason::kNone;
}

TaskRejectReason CalibrationTask::store(const StarTrackerSample& s) {
  const int k = s.tracker_id;
  if (!trackers_[k].push_back(s)) return TaskRejectReason::kBufferFull;
  health_.tracker_buffer_fill[k] = trackers_[k].size();
  return TaskRejectReason::kNone;
}

TaskRejectReason CalibrationTask::check(const GpsFix& g) const {
  if (!std::isfinite(g.t_s) || !g.R_J.allFinite() || !g.V_J.allFinite()) return TaskRejectReason::kNonFinite;
  return TaskRejectReason::kNone;
}

bool CalibrationTask::gps_plausible(const GpsFix& g) const {
  if (!have_gps_anchor_ || config_.gps_max_jump_m <= 0.0) return true;
  const double dt = g.t_s - gps_anchor_.t_s;  // >= 0: the stream's order is checked first
  if (dt > config_.interpolation.max_gps_gap_s) return true;
  const Vec3 predicted = predict_earth_fixed_position(gps_anchor_.R_J, gps_anchor_.V_J, dt);
  return (g.R_J - predicted).norm() <= config_.gps_max_jump_m;  // false for NaN too
}

TaskRejectReason CalibrationTask::store(const GpsFix& g) {
  const bool plausible = gps_plausible(g);
  gps_anchor_ = g;
  have_gps_anchor_ = true;
  if (!plausible) return TaskRejectReason::kImplausible;
  if (!gps_.push_back(g)) return TaskRejectReason::kBufferFull;
  health_.gps_buffer_fill = gps_.size();
  return TaskRejectReason::kNone;
}

TaskRejectReason CalibrationTask::check(const MarkerCentroid& m) const {
  if (!std::isfinite(m.t_exposure_s) || !std::isfinite(m.x_m) || !std::isfinite(m.y_m)) {
    return TaskRejectReason::kNonFinite;
  }
  const Result<Vec3> los = line_of_sight(config_.onboard.camera, m.x_m, m.y_m);
  if (!los.ok()) return reason_from_status(los.status);
  if (find_marker(m.marker_id) == nullptr) return TaskRejectReason::kUnknownMarker;
  return TaskRejectReason::kNone;
}

TaskRejectReason CalibrationTask::store(const MarkerCentroid& m) {
  if (have_resolved_) {
    const int cmp = compare_keys(m, last_resolved_);
    if (cmp == 0) return TaskRejectReason::kDuplicate;
    if (cmp < 0) return TaskRejectReason::kOutOfOrder;  // its turn has passed
  }
  // Sorted insertion: after every pending centroid with a key <= m's.
  int pos = n_pending_;
  while (pos > 0 && compare_keys(pending_[pos - 1], m) > 0) --pos;
  if (pos > 0 && compare_keys(pending_[pos - 1], m) == 0) return TaskRejectReason::kDuplicate;
  if (n_pending_ == kMaxPendingCentroids) return TaskRejectReason::kBufferFull;
  for (int i = n_pending_; i > pos; --i) pending_[i] = pending_[i - 1];
  pending_[pos] = m;
  ++n_pending_;
  health_.centroids_pending = static_cast<std::uint32_t>(n_pending_);
  return TaskRejectReason::kNone;
}

void CalibrationTask::mark_resolved(const MarkerCentroid& c) {
  last_resolved_ = c;
  have_resolved_ = true;
}

void CalibrationTask::reject_pending(TaskRejectReason r, const MarkerCentroid& c) {
  reject(health_.centroid, r);
  mark_resolved(c);
}

const Mat3& CalibrationTask::C_JI_at(double t) {
  if (!have_cji_ || cji_t_ != t) {
    // Precession-nutation held on its grid (earth_orientation.hpp): the
    // IAU 2006/2000A series once a minute instead of once an exposure.
    const double t_q = precession_nutation_grid_time(t, config_.precession_nutation_hold_s);
    if (!have_q_ || q_t_ != t_q) {
      q_ = celestial_to_intermediate(config_.eop, t_q);
      q_t_ = t_q;
      have_q_ = true;
    }
    cji_ = itrs_from_gcrs(config_.eop, t, q_);
    cji_t_ = t;
    have_cji_ = true;
  }
  return cji_;
}

bool CalibrationTask::resolve_pending(double tick) {
  // Only samples stamped at or before the tick are used, so the outcome of a
  // step depends on the tick and the sample times, not on when samples that
  // belong to a later tick happened to arrive.
  TrackerSpan spans[kMaxTrackers];
  for (int k = 0; k < config_.num_trackers; ++k) {
    const StarTrackerSample* d = trackers_[k].data();
    spans[k] = TrackerSpan{d, count_at_or_before(d, trackers_[k].size(), tick)};
  }
  const int n_gps = count_at_or_before(gps_.data(), gps_.size(), tick);

  // One image at a time (its pending centroids are adjacent: same exposure and
  // image id): every observation formed first, then the pair check, then the
  // updates in key order. The observations do not depend on the calibrator,
  // so without a refusal by the check this is the per-marker sequence exactly.
  bool called = false;
  int done = 0;
  while (done < n_pending_) {
    if (pending_[done].t_exposure_s > tick) break;  // sorted: every later centroid is in the future too
    const int end = image_end(done);
    if (!gather_image(done, end, tick, spans, n_gps)) break;  // strict order: wait for a later tick
    check_marker_pairs();
    called = apply_image(done) || called;
    done = end;
  }
  // The resolved centroids are exactly the prefix [0, done).
  for (int i = done; i < n_pending_; ++i) pending_[i - done] = pending_[i];
  n_pending_ -= done;
  return called;
}

int CalibrationTask::image_end(int first) const {
  const MarkerCentroid& m = pending_[first];
  int end = first + 1;
  while (end < n_pending_ && end - first < kMaxPairCheckMarkers && pending_[end].t_exposure_s == m.t_exposure_s &&
         pending_[end].image_id == m.image_id) {
    ++end;
  }
  return end;
}

bool CalibrationTask::gather_image(int first, int end, double tick, const TrackerSpan* spans, int n_gps) {
  group_.n = end - first;
  for (int k = 0; k < group_.n; ++k) {
    const MarkerCentroid& m = pending_[first + k];
    group_.reason[k] = TaskRejectReason::kNone;
    if (tick - m.t_exposure_s > config_.max_wait_s) {
      group_.reason[k] = TaskRejectReason::kTimedOut;
      continue;
    }
    const CatalogueEntry* entry = find_marker(m.marker_id);  // catalogue may have been reloaded
    if (entry == nullptr) {
      group_.reason[k] = TaskRejectReason::kUnknownMarker;
      continue;
    }
    const TaskResult<MarkerObservation> obs =
        observation_at([this](double t_exposure) -> const Mat3& { return C_JI_at(t_exposure); }, spans,
                       config_.num_trackers, gps_.data(), n_gps, m, entry->r_J, config_.interpolation);
    // Every marker of the image shares its exposure, so the first one that has
    // to wait is the first one formed; nothing of the image is resolved yet.
    if (obs.reason == TaskRejectReason::kNoSampleYet) return false;
    group_.reason[k] = obs.reason;
    group_.obs[k] = obs.value;
  }
  return true;
}

void CalibrationTask::check_marker_pairs() {
  const MarkerPairCheck& pc = config_.pair_check;
  if (!(pc.gate > 0.0)) return;
  int testable = 0;
  for (int i = 0; i < group_.n; ++i) testable += group_.reason[i] == TaskRejectReason::kNone ? 1 : 0;
  if (testable < 2) return;
  bool any_fail = false;
  for (int i = 0; i < group_.n; ++i) {
    for (int j = i + 1; j < group_.n; ++j) {
      bool fail = false;
      if (group_.reason[i] == TaskRejectReason::kNone && group_.reason[j] == TaskRejectReason::kNone) {
        const MarkerObservation& a = group_.obs[i];
        const MarkerObservation& b = group_.obs[j];
        // One spacecraft position per image: the markers share the exposure.
        const Result<MarkerPairAngle> p = marker_pair_angle(config_.onboard.camera, Vec2(a.x_m, a.y_m),
                                                            Vec2(b.x_m, b.y_m), a.R_J, a.r_J, b.r_J, pc.noise);
        if (p.ok()) {
          ++health_.marker_pairs_checked;
          const double u = p.value.residual_rad / p.value.sigma_rad;
          fail = !(u * u <= pc.gate);
        }
      }
      group_.fails[i][j] = fail;
      group_.fails[j][i] = fail;
      any_fail = any_fail || fail;
    }
  }
  if (any_fail) refuse_worst_markers();
}

void CalibrationTask::refuse_worst_markers() {
  // Each round refuses at least one marker, so at most n rounds.
  for (int round = 0; round < group_.n; ++round) {
    std::array<int, kMaxPairCheckMarkers> count{};
    int worst = 0;
    for (int i = 0; i < group_.n; ++i) {
      if (group_.reason[i] != TaskRejectReason::kNone) continue;
      for (int j = 0; j < group_.n; ++j) {
        if (group_.reason[j] == TaskRejectReason::kNone && group_.fails[i][j]) ++count[i];
      }
      worst = std::max(worst, count[i]);
    }
    if (worst == 0) return;
    for (int i = 0; i < group_.n; ++i) {
      if (group_.reason[i] == TaskRejectReason::kNone && count[i] == worst) {
        group_.reason[i] = TaskRejectReason::kInconsistentPair;
      }
    }
  }
}

bool CalibrationTask::apply_image(int first) {
  bool called = false;
  for (int k = 0; k < group_.n; ++k) {
    const MarkerCentroid& m = pending_[first + k];
    if (group_.reason[k] != TaskRejectReason::kNone) {
      reject_pending(group_.reason[k], m);
      continue;
    }
    const Status s = calibrator_.update(group_.obs[k]);
    called = true;
    estimate_.t_s = m.t_exposure_s;
    if (s == Status::kOk) {
      ++health_.centroids_applied;
      mark_resolved(m);
      log_update(group_.obs[k], false);
    } else {
      ++health_.core_rejected[static_cast<int>(s)];
      reject_pending(TaskRejectReason::kCoreRejected, m);
      if (s == Status::kInnovationGate) log_update(group_.obs[k], true);
    }
  }
  return called;
}

void CalibrationTask::log_update(const MarkerObservation& obs, bool gated) {
  RecoveryLog& log = recovery_;
  if (config_.recovery.gated_markers == 0) return;
  if (!gated && (log.overflowed || log.n_applied >= kRecoveryLogCapacity)) {
    // Past the log: a rebuild could no longer reproduce the estimate, so no
    // recovery any more; the gated entries of the window are dropped.
    log.overflowed = true;
    ++health_.recovery_log_overflow;
    drop_gated_entries();
    return;
  }
  if (log.overflowed) return;
  ++log.updates;
  forget_old_gated();
  // Room: at most 2 x gated_markers gated entries are in the window.
  RecoveryEntry& e = log.entries[static_cast<std::size_t>(log.n++)];
  e.obs = obs;
  e.update = log.updates;
  e.gated = gated;
  if (!gated) {
    ++log.n_applied;
    return;
  }
  int in_window = 0;
  for (int i = 0; i < log.n; ++i) in_window += log.entries[static_cast<std::size_t>(i)].gated ? 1 : 0;
  if (in_window >= config_.recovery.gated_markers) recover();
}

void CalibrationTask::forget_old_gated() {
  // The window: the last 2 x gated_markers updates, this one included.
  RecoveryLog& log = recovery_;
  const std::uint32_t window = 2u * static_cast<std::uint32_t>(config_.recovery.gated_markers);
  for (int i = 0; i < log.n; ++i) {
    RecoveryEntry& e = log.entries[static_cast<std::size_t>(i)];
    recovery_scratch_.keep[static_cast<std::size_t>(i)] = !e.gated || log.updates - e.update < window;
  }
  compact_recovery_log();
}

void CalibrationTask::compact_recovery_log() {
  // Keeps the entries marked in recovery_scratch_.keep, in their order.
  RecoveryLog& log = recovery_;
  int w = 0;
  int applied = 0;
  for (int i = 0; i < log.n; ++i) {
    if (!recovery_scratch_.keep[static_cast<std::size_t>(i)]) continue;
    if (w != i) log.entries[static_cast<std::size_t>(w)] = log.entries[static_cast<std::size_t>(i)];
    applied += log.entries[static_cast<std::size_t>(w)].gated ? 0 : 1;
    ++w;
  }
  log.n = w;
  log.n_applied = applied;
}

void CalibrationTask::drop_gated_entries() {
  for (int i = 0; i < recovery_.n; ++i) {
    recovery_scratch_.keep[static_cast<std::size_t>(i)] = !recovery_.entries[static_cast<std::size_t>(i)].gated;
  }
  compact_recovery_log();
}

int CalibrationTask::keep_list(bool applied_only) {
  // The kept entries (or only the applied ones), in order, for rebuild().
  RecoveryScratch& rs = recovery_scratch_;
  int m = 0;
  for (int i = 0; i < recovery_.n; ++i) {
    const RecoveryEntry& e = recovery_.entries[static_cast<std::size_t>(i)];
    if (applied_only ? !e.gated : rs.keep[static_cast<std::size_t>(i)]) rs.kept[static_cast<std::size_t>(m++)] = &e.obs;
  }
  return m;
}

void CalibrationTask::recover() {
  ++health_.gated_runs;
  RecoveryScratch& rs = recovery_scratch_;
  for (int i = 0; i < recovery_.n; ++i) rs.keep[static_cast<std::size_t>(i)] = true;
  if (find_consensus()) {
    settle_recovery();
    return;
  }
  // Back to the estimate before the recovery: the applied entries are what
  // the live updates applied, in their order, so this is that state bit for
  // bit. It cannot fail (the same calls succeeded live); if it did, the log
  // would no longer match the estimate: no recovery any more.
  ++health_.recovery_abandoned;
  if (calibrator_.rebuild(rs.kept.data(), keep_list(true)) != Status::kOk) recovery_.overflowed = true;
  drop_gated_entries();  // the gated ones stay refused
}

bool CalibrationTask::find_consensus() {
  // Each round: the calibrator rebuilt from the entries still kept, then the
  // one with the largest residual against it dropped if that is above the gate.
  RecoveryScratch& rs = recovery_scratch_;
  for (int round = 0; round <= kMaxRecoveryDrops; ++round) {
    if (calibrator_.rebuild(rs.kept.data(), keep_list(false)) != Status::kOk) return false;
    int worst = -1;
    double worst_nis = config_.onboard.gate_nis;
    for (int i = 0; i < recovery_.n; ++i) {
      if (!rs.keep[static_cast<std::size_t>(i)]) continue;
      double nis = 0.0;
      if (calibrator_.innovation_nis(recovery_.entries[static_cast<std::size_t>(i)].obs, nis) != Status::kOk) {
        return false;
      }
      if (nis > worst_nis) {
        worst = i;
        worst_nis = nis;
      }
    }
    if (worst < 0) return true;  // every entry kept is consistent with their estimate
    if (round == kMaxRecoveryDrops) break;
    rs.keep[static_cast<std::size_t>(worst)] = false;
  }
  return false;  // more gross errors than kMaxRecoveryDrops: no consensus
}

void CalibrationTask::settle_recovery() {
  // The calibrator holds the consensus; the log and the counters follow it.
  int changed = 0;
  for (int i = 0; i < recovery_.n; ++i) {
    RecoveryEntry& e = recovery_.entries[static_cast<std::size_t>(i)];
    const bool keep = recovery_scratch_.keep[static_cast<std::size_t>(i)];
    if (!e.gated && !keep) {
      --health_.centroids_applied;
      reject(health_.centroid, TaskRejectReason::kRolledBack);
      ++changed;
    } else if (e.gated && keep) {
      readmit();
      e.gated = false;
      ++changed;
    }
  }
  compact_recovery_log();  // a gated entry not kept stays refused by the gate
  if (changed > 0) ++health_.recoveries;
  if (recovery_.n_applied > kRecoveryLogCapacity) recovery_.overflowed = true;  // readmitted past it: as full
}

void CalibrationTask::readmit() {
  // Its refusal by the gate is taken back: it is applied now.
  --health_.centroid.rejected_total;
  --health_.centroid.rejected[static_cast<int>(TaskRejectReason::kCoreRejected)];
  --health_.core_rejected[static_cast<int>(Status::kInnovationGate)];
  ++health_.centroids_applied;
  ++health_.recovery_readmitted;
}

void CalibrationTask::take_snapshot(double tick) {
  const OnboardCounters& oc = calibrator_.counters();
  estimate_.tick_s = tick;
  estimate_.theta_hat = calibrator_.theta_hat();
  estimate_.C_EK = calibrator_.C_EK();
  estimate_.P = calibrator_.covariance();
  estimate_.accepted = oc.accepted;
  estimate_.rejected = oc.rejected_total;
  estimate_.markers_processed = oc.accepted + oc.rejected_total;
  ++estimate_.sequence;
}

void CalibrationTask::refresh_levels() {
  for (int k = 0; k < kMaxTrackers; ++k) health_.tracker_buffer_fill[k] = trackers_[k].size();
  health_.gps_buffer_fill = gps_.size();
  health_.centroids_pending = static_cast<std::uint32_t>(n_pending_);
  health_.catalogue_size = n_catalogue_;
  health_.core_unconverged = calibrator_.counters().unconverged;
}

Status CalibrationTask::step(double tick_time_s) {
  new_estimate_ = false;
  have_next_tick_ = false;  // the announcement covered this tick's inputs only
  if (!initialised_) {
    ++health_.ticks_rejected;
    return Status::kNotInitialised;
  }
  if (!std::isfinite(tick_time_s)) {
    ++health_.ticks_rejected;
    return Status::kNonFinite;
  }
  if (have_tick_ && tick_time_s < health_.last_tick_s) {
    ++health_.ticks_rejected;
    return Status::kBadParameter;
  }
  have_tick_ = true;
  ++health_.ticks;
  health_.last_tick_s = tick_time_s;

  if (resolve_pending(tick_time_s)) {
    take_snapshot(tick_time_s);
    new_estimate_ = true;
  }

  // Trim: no centroid older than tick - max_wait_s will ever be processed (it
  // times out first), and one sample at or before that horizon still brackets
  // anything newer. Trimming therefore never changes an outcome.
  const double horizon = tick_time_s - config_.max_wait_s;
  for (int k = 0; k < config_.num_trackers; ++k) {
    trackers_[k].trim_keep_last_at_or_before(horizon, InputTraits<StarTrackerSample>::time_of);
  }
  gps_.trim_keep_last_at_or_before(horizon, InputTraits<GpsFix>::time_of);
  refresh_levels();
  return Status::kOk;
}

}  // namespace calib
