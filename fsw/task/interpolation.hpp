#pragma once
// Sensor interpolation to an exposure time, as pure free functions on
// pointer + count arrays of time-ordered samples. The flight task applies them
// to its ring buffers (RingBuffer::data()/size() is contiguous); the ground tool
// applies the same functions to std::vector data (v.data(), int(v.size())).
//
// Preconditions shared by every function taking samples: the samples are in
// non-decreasing time order (the task guarantees it; other callers sort first).
// Only the samples that bracket t are read and checked, so the cost is one
// binary search plus O(1).
//
// Failure reasons (TaskResult::reason):
//   kNotBracketed  t is earlier than the first sample: no future sample can help.
//   kNoSampleYet   no sample at or after t (or no sample at all): a later sample may.
//   kSampleGap     the two bracketing samples are further apart than max_gap_s.
//   kNonFinite / kNonUnitQuaternion  a bracketing sample (or t) is invalid.
//   kBadArgument   null pointer with n > 0, n < 0, bad tolerance, mixed tracker ids.
#include <cmath>
#include <limits>

#include "calib/core/onboard_calibrator.hpp"
#include "calib/core/sensor_samples.hpp"
#include "calib/core/types.hpp"
#include "calib/task/task_status.hpp"

namespace calib {

inline constexpr double kNoGapLimit = std::numeric_limits<double>::infinity();

// Largest number of trackers attitude_at() averages (a bound for its local arrays).
inline constexpr int kMaxAveragedTrackers = 8;

inline double sample_time(const StarTrackerSample& s) { return s.t_s; }
inline double sample_time(const GpsFix& g) { return g.t_s; }

// Where t falls among the samples: lo <= hi with t_lo <= t <= t_hi. lo == hi
// when t equals a sample time exactly (the first such sample); then u = 0.
struct Bracket {
  int lo{0};
  int hi{0};
  double u{0.0};  // (t - t_lo) / (t_hi - t_lo)
  [[nodiscard]] bool exact() const { return lo == hi; }
};

// Index of the first sample with time >= t (n if none). Binary search.
template <class S>
int first_at_or_after(const S* samples, int n, double t) {
  int lo = 0;
  int hi = n;
  while (lo < hi) {
    const int mid = lo + (hi - lo) / 2;
    if (sample_time(samples[mid]) < t) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  return lo;
}

// Number of samples with time <= t (the prefix usable at tick t). Binary search.
template <class S>
int count_at_or_before(const S* samples, int n, double t) {
  int lo = 0;
  int hi = n;
  while (lo < hi) {
    const int mid = lo + (hi - lo) / 2;
    if (sample_time(samples[mid]) <= t) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  return lo;
}

template <class S>
TaskResult<Bracket> find_bracket(const S* samples, int n, double t, double max_gap_s) {
  using R = TaskResult<Bracket>;
  if (n < 0 || (samples == nullptr && n > 0)) return R::failure(TaskRejectReason::kBadArgument);
  if (!(max_gap_s > 0.0)) return R::failure(TaskRejectReason::kBadArgument);  // also NaN
  if (!std::isfinite(t)) return R::failure(TaskRejectReason::kNonFinite);
  const int i = first_at_or_after(samples, n, t);
  if (i == n) return R::failure(TaskRejectReason::kNoSampleYet);
  const double t_hi = sample_time(samples[i]);
  if (t_hi == t) return R::success(Bracket{i, i, 0.0});
  if (i == 0) return R::failure(TaskRejectReason::kNotBracketed);
  const double t_lo = sample_time(samples[i - 1]);
  const double dt = t_hi - t_lo;
  if (dt > max_gap_s) return R::failure(TaskRejectReason::kSampleGap);
  return R::success(Bracket{i - 1, i, (t - t_lo) / dt});
}

// Attitude q_IE of ONE tracker at t: calib::slerp between the two bracketing
// samples (short arc); the stored quaternion itself, bit for bit, when t equals
// a sample time. The bracketing samples must carry the same tracker_id.
TaskResult<Quat> interpolate_attitude(const StarTrackerSample* samples, int n, double t,
                                      double max_gap_s = kNoGapLimit);

// Average of n synchronous attitudes of the same frame from different trackers:
// each quaternion is sign-aligned with q[0] (q and -q are the same rotation),
// the aligned quaternions are summed and the sum is normalised. For attitudes
// within an angle d of each other this differs from the rotation-vector
// (tangent-space) mean by third-order terms, at most ~d^3/4: 2.6e-13 rad for
// d = 20 arcsec (measured: rounding level, 8e-15 rad) and 1.7e-9 rad measured
// for d = 20 arcmin (tests/task/test_interpolation.cpp). It is therefore exact
// for the arcsec-level disagreement of healthy trackers; it is not meant for
// large differences (attitude_at() can reject those, kTrackerDisagreement).
// n == 1 returns q[0] bit for bit. Inputs must be finite and unit within the
// core tolerance.
TaskResult<Quat> average_attitudes(const Quat* q, int n);

// Largest rotation angle (rad) between `mean` and any of q[0..n).
double max_angle_from(const Quat& mean, const Quat* q, int n);

// One tracker's time-ordered samples.
struct TrackerSpan {
  const StarTrackerSample* samples{nullptr};
  int count{0};
};

struct InterpolationTolerances {
  double max_tracker_gap_s{kNoGapLimit};     // bracketing tracker samples at most this far apart
  double max_gps_gap_s{kNoGapLimit};         // bracketing GPS fixes at most this far apart
  double max_tracker_disagreement_rad{0.0};  // tracker vs mean attitude; 0 = no check
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.max_tracker_gap_s, s.max_gps_gap_s, s.max_tracker_disagreement_rad);
  }

  [[nodiscard]] Status validate() const;
};

// Attitude at t from n_trackers trackers: each interpolated (interpolate_attitude),
// then averaged (average_attitudes). A failure that no future sample can repair
// (kNotBracketed, kSampleGap, invalid data) takes precedence over kNoSampleYet;
// among those the lowest tracker index wins. With max_disagreement_rad > 0, an
// attitude further than that from the mean fails with kTrackerDisagreement.
TaskResult<Quat> attitude_at(const TrackerSpan* trackers, int n_trackers, double t,
                             const InterpolationTolerances& tol);

// GPS state at t by cubic Hermite interpolation of the position, using position
// and velocity of the two bracketing fixes; V_J of the result is the derivative
// of the same cubic. The fix itself, bit for bit, when t equals a fix time.
// Error bound for a smooth trajectory: |dR| <= dt^4 / 384 * max|d^4R/dt^4|,
// which for a 670 km orbit (|d^4R/dt^4| ~ w^4 r ~ 1e-5 m/s^4) is ~2e-9 m at
// dt = 0.5 s and ~3e-8 m at 1 s - far below GPS noise.
TaskResult<GpsFix> interpolate_gps(const GpsFix* fixes, int n, double t,
                                   double max_gap_s = kNoGapLimit);

// Precedence of failures when several sensors are needed: a permanent failure
// beats kNoSampleYet, which beats success; between two permanent ones the
// first wins.
constexpr TaskRejectReason combine_reasons(TaskRejectReason first, TaskRejectReason second) {
  const bool first_permanent =
      first != TaskRejectReason::kNone && first != TaskRejectReason::kNoSampleYet;
  const bool second_permanent =
      second != TaskRejectReason::kNone && second != TaskRejectReason::kNoSampleYet;
  if (first_permanent) return first;
  if (second_permanent) return second;
  if (first == TaskRejectReason::kNoSampleYet || second == TaskRejectReason::kNoSampleYet) {
    return TaskRejectReason::kNoSampleYet;
  }
  return TaskRejectReason::kNone;
}

// The tracker frame and the spacecraft at one exposure: the one place where
// "the sensors at the exposure time" is computed (the flight task, the ground
// tool and the tests all come here).
struct ExposureGeometry {
  Mat3 C_JE;  // C_JI(t) C_IE(t): the trackers interpolated and averaged, in J
  Vec3 R_J;   // GPS position interpolated to t
};

// C_JE = C_JI * dcm_from_quaternion(q_IE) and R_J, checked (kNonFinite, the quaternion's checks).
TaskResult<ExposureGeometry> exposure_geometry(const Mat3& C_JI, const Quat& q_IE, const Vec3& R_J);

// The geometry at t from the sensor histories: attitude_at and interpolate_gps
// at t (failures combined, trackers first, then GPS), then C_JE with
// C_JI = earth_rotation(t). earth_rotation is any callable double -> Mat3 (or
// const Mat3&): itrs_from_gcrs at fixed parameters, or the task's per-exposure
// cache. It is called only when both sensors are available, so a cache sees
// only the times that are used.
template <class EarthRotation>
TaskResult<ExposureGeometry> exposure_geometry_at(EarthRotation&& earth_rotation, const TrackerSpan* trackers,
                                                  int n_trackers, const GpsFix* fixes, int n_fixes, double t,
                                                  const InterpolationTolerances& tol) {
  using R = TaskResult<ExposureGeometry>;
  const TaskResult<Quat> q = attitude_at(trackers, n_trackers, t, tol);
  const TaskResult<GpsFix> g = interpolate_gps(fixes, n_fixes, t, tol.max_gps_gap_s);
  const TaskRejectReason reason = combine_reasons(q.reason, g.reason);
  if (reason != TaskRejectReason::kNone) return R::failure(reason);  // t is finite past here
  const Mat3& C_JI = earth_rotation(t);
  return exposure_geometry(C_JI, q.value, g.value.R_J);
}

// The calib::MarkerObservation of centroid c: the geometry at its exposure (from
// exposure_geometry), the catalogue position r_J, its (x, y) and its ids (which
// key the core's per-image and per-marker nuisance states).
TaskResult<MarkerObservation> make_marker_observation(const ExposureGeometry& g, const Vec3& r_J,
                                                      const MarkerCentroid& c);

// exposure_geometry_at(c.t_exposure_s) + make_marker_observation.
template <class EarthRotation>
TaskResult<MarkerObservation> observation_at(EarthRotation&& earth_rotation, const TrackerSpan* trackers,
                                             int n_trackers, const GpsFix* fixes, int n_fixes,
                                             const MarkerCentroid& c, const Vec3& r_J,
                                             const InterpolationTolerances& tol) {
  const TaskResult<ExposureGeometry> g =
      exposure_geometry_at(earth_rotation, trackers, n_trackers, fixes, n_fixes, c.t_exposure_s, tol);
  if (!g.ok()) return TaskResult<MarkerObservation>::failure(g.reason);
  return make_marker_observation(g.value, r_J, c);
}

}  // namespace calib
