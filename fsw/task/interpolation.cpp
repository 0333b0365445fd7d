#include "calib/task/interpolation.hpp"

#include <algorithm>
#include <cmath>

#include "calib/core/rotations.hpp"

namespace calib {

namespace {

TaskRejectReason check_quaternion(const Quat& q) {
  const Vec4 c = q.coeffs();
  if (!c.allFinite()) return TaskRejectReason::kNonFinite;
  if (std::abs(c.norm() - 1.0) > kQuaternionNormTolerance) return TaskRejectReason::kNonUnitQuaternion;
  return TaskRejectReason::kNone;
}

bool finite_fix(const GpsFix& f) { return std::isfinite(f.t_s) && f.R_J.allFinite() && f.V_J.allFinite(); }

bool valid_gap(double g) { return g > 0.0; }  // false for NaN; +inf allowed

}  // namespace

Status InterpolationTolerances::validate() const {
  if (std::isnan(max_tracker_gap_s) || std::isnan(max_gps_gap_s) ||
      !std::isfinite(max_tracker_disagreement_rad)) {
    return Status::kNonFinite;
  }
  if (!valid_gap(max_tracker_gap_s) || !valid_gap(max_gps_gap_s) ||
      max_tracker_disagreement_rad < 0.0) {
    return Status::kBadParameter;
  }
  return Status::kOk;
}

TaskResult<Quat> interpolate_attitude(const StarTrackerSample* samples, int n, double t,
                                      double max_gap_s) {
  using R = TaskResult<Quat>;
  const TaskResult<Bracket> b = find_bracket(samples, n, t, max_gap_s);
  if (!b.ok()) return R::failure(b.reason);
  const StarTrackerSample& s0 = samples[b.value.lo];
  const TaskRejectReason r0 = check_quaternion(s0.q_IE);
  if (r0 != TaskRejectReason::kNone) return R::failure(r0);
  if (b.value.exact()) return R::success(s0.q_IE);
  const StarTrackerSample& s1 = samples[b.value.hi];
  if (s1.tracker_id != s0.tracker_id) return R::failure(TaskRejectReason::kBadArgument);
  const TaskRejectReason r1 = check_quaternion(s1.q_IE);
  if (r1 != TaskRejectReason::kNone) return R::failure(r1);
  return R::success(slerp(s0.q_IE, s1.q_IE, b.value.u));
}

TaskResult<Quat> average_attitudes(const Quat* q, int n) {
  using R = TaskResult<Quat>;
  if (q == nullptr || n < 1) return R::failure(TaskRejectReason::kBadArgument);
  for (int k = 0; k < n; ++k) {
    const TaskRejectReason r = check_quaternion(q[k]);
    if (r != TaskRejectReason::kNone) return R::failure(r);
  }
  if (n == 1) return R::success(q[0]);
  const Vec4 ref = q[0].coeffs();
  Vec4 sum = ref;
  for (int k = 1; k < n; ++k) {
    const Vec4 c = q[k].coeffs();
    sum += (ref.dot(c) < 0.0) ? Vec4(-c) : c;
  }
  // Every aligned term has a non-negative dot product with ref, so
  // ref . sum >= |ref|^2 ~ 1 and the norm is bounded away from zero.
  const double norm = sum.norm();
  Quat mean;
  mean.coeffs() = sum / norm;
  return R::success(mean);
}

double max_angle_from(const Quat& mean, const Quat* q, int n) {
  double worst = 0.0;
  for (int k = 0; k < n; ++k) {
    const Quat d = mean.conjugate() * q[k];
    // Angle of d, independent of its sign: 2 atan2(|v|, |w|).
    const double angle = 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
    worst = std::max(worst, angle);
  }
  return worst;
}

TaskResult<Quat> attitude_at(const TrackerSpan* trackers, int n_trackers, double t,
                             const InterpolationTolerances& tol) {
  using R = TaskResult<Quat>;
  if (trackers == nullptr || n_trackers < 1 || n_trackers > kMaxAveragedTrackers) {
    return R::failure(TaskRejectReason::kBadArgument);
  }
  if (tol.validate() != Status::kOk) return R::failure(TaskRejectReason::kBadArgument);
  Quat q[kMaxAveragedTrackers];
  TaskRejectReason reason = TaskRejectReason::kNone;
  for (int k = 0; k < n_trackers; ++k) {
    const TaskResult<Quat> r =
        interpolate_attitude(trackers[k].samples, trackers[k].count, t, tol.max_tracker_gap_s);
    reason = combine_reasons(reason, r.reason);
    q[k] = r.value;
  }
  if (reason != TaskRejectReason::kNone) return R::failure(reason);
  const TaskResult<Quat> mean = average_attitudes(q, n_trackers);
  if (!mean.ok()) return mean;
  if (tol.max_tracker_disagreement_rad > 0.0 && n_trackers > 1 &&
      !(max_angle_from(mean.value, q, n_trackers) <= tol.max_tracker_disagreement_rad)) {
    return R::failure(TaskRejectReason::kTrackerDisagreement);
  }
  return mean;
}

TaskResult<GpsFix> interpolate_gps(const GpsFix* fixes, int n, double t, double max_gap_s) {
  using R = TaskResult<GpsFix>;
  const TaskResult<Bracket> b = find_bracket(fixes, n, t, max_gap_s);
  if (!b.ok()) return R::failure(b.reason);
  const GpsFix& f0 = fixes[b.value.lo];
  if (!finite_fix(f0)) return R::failure(TaskRejectReason::kNonFinite);
  if (b.value.exact()) return R::success(f0);
  const GpsFix& f1 = fixes[b.value.hi];
  if (!finite_fix(f1)) return R::failure(TaskRejectReason::kNonFinite);

  // Cubic Hermite basis on s in (0, 1), dt = t1 - t0. The position is written
  // as p0 + h01 (p1 - p0) + dt (h10 v0 + h11 v1) (h00 = 1 - h01), which keeps the
  // rounding of the ~7e6 m coordinates at the level of their last bit.
  const double s = b.value.u;
  const double dt = f1.t_s - f0.t_s;
  const double s2 = s * s;
  const double s3 = s2 * s;
  const double h01 = -2.0 * s3 + 3.0 * s2;
  const double h10 = s3 - 2.0 * s2 + s;
  const double h11 = s3 - s2;
  const double d01 = 6.0 * (s - s2);          // dh01/ds = -dh00/ds
  const double d10 = 3.0 * s2 - 4.0 * s + 1.0;
  const double d11 = 3.0 * s2 - 2.0 * s;
  const Vec3 dp = f1.R_J - f0.R_J;
  GpsFix out;
  out.t_s = t;
  out.R_J = f0.R_J + h01 * dp + dt * (h10 * f0.V_J + h11 * f1.V_J);
  out.V_J = (d01 / dt) * dp + d10 * f0.V_J + d11 * f1.V_J;
  return R::success(out);
}

TaskResult<ExposureGeometry> exposure_geometry(const Mat3& C_JI, const Quat& q_IE, const Vec3& R_J) {
  using R = TaskResult<ExposureGeometry>;
  if (!C_JI.allFinite() || !R_J.allFinite()) return R::failure(TaskRejectReason::kNonFinite);
  const Result<Mat3> C_IE = dcm_from_quaternion(q_IE);
  if (!C_IE.ok()) return R::failure(reason_from_status(C_IE.status));
  return R::success(ExposureGeometry{C_JI * C_IE.value, R_J});
}

TaskResult<MarkerObservation> make_marker_observation(const ExposureGeometry& g, const Vec3& r_J,
                                                      const MarkerCentroid& c) {
  using R = TaskResult<MarkerObservation>;
  // g is exposure_geometry()'s, already checked.
  if (!r_J.allFinite() || !std::isfinite(c.x_m) || !std::isfinite(c.y_m)) {
    return R::failure(TaskRejectReason::kNonFinite);
  }
  MarkerObservation obs{};
  obs.C_JE = g.C_JE;
  obs.R_J = g.R_J;
  obs.r_J = r_J;
  obs.x_m = c.x_m;
  obs.y_m = c.y_m;
  obs.image_id = c.image_id;
  obs.t_s = c.t_exposure_s;
  obs.marker_id = c.marker_id;
  return R::success(obs);
}

}  // namespace calib
