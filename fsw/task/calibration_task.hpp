#pragma once
// The onboard calibration task (design.md "the onboard scenario"), DDS-free.
//
// Inputs (calib/task/input_channels.hpp) are buffered by on_input, which only
// validates and stores. step(tick) is the only place that does work: it resolves
// pending centroids in a deterministic order, interpolates the sensors to each
// exposure, checks an image's markers against each other (MarkerPairCheck),
// applies OnboardCalibrator::update per marker of the image, trims
// old samples and publishes a new estimate snapshot when the calibrator ran.
// See fsw/task/README.md for the state machine, ordering rules, capacities and
// the rejection reasons.
//
// Memory: everything is a member of fixed size (263 kB with the default
// capacities, the recovery log's 23 kB included): give the task static storage (or allocate it once before the
// run), not a small thread stack. No member function allocates.
#include <array>
#include <cstddef>
#include <cstdint>
#include <tuple>

#include "calib/core/earth_orientation.hpp"
#include "calib/core/onboard_calibrator.hpp"
#include "calib/core/sensor_samples.hpp"
#include "calib/core/status.hpp"
#include "calib/core/types.hpp"
#include "calib/task/input_channels.hpp"
#include "calib/task/interpolation.hpp"
#include "calib/task/onboard_tuning.hpp"
#include "calib/task/ring_buffer.hpp"
#include "calib/task/task_status.hpp"

namespace calib {

// Capacity of the catalogue (those of the inputs: input_channels.hpp).
inline constexpr int kMaxCatalogueEntries = 256;     // known markers
// Markers of one image checked against each other at once (the marker-pair
// check); an image with more pending catalogued markers is checked in groups
// of this many, in marker-id order.
inline constexpr int kMaxPairCheckMarkers = 16;

// The marker-pair angle check (docs/reliability.md "Marker-pair check"): before
// any update of an image, every pair of its catalogued markers whose
// observations could be formed is tested, (residual / sigma)^2 <= gate with
// marker_pair_angle() (calib/core/pair_angle.hpp). A marker refused by it
// (kInconsistentPair) reaches no update. Which ones: repeatedly, among the
// markers not yet refused, those taking part in the most failing pairs, until
// no failing pair is left - with two markers both, with three or more the one
// that disagrees with the others.
inline constexpr double kMaxPairGate = 1e4;
struct MarkerPairCheck {
  // chi-square, 1 dof: 23.93 is a false alarm in 10^6 pairs; 0 = off; 0 .. 1e4.
  double gate{pair_gate_for(kFlightGateFalseAlarm)};
  PairAngleNoise noise{};  // the sensor specification's (pair_angle_noise)
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.gate, s.noise);
  }
};
static_assert(kMaxTrackers <= kMaxAveragedTrackers, "attitude_at() bound");

// The recovery from a run of gated markers (fsw/task/README.md "Recovery",
// docs/reliability.md "Fault campaigns"). While the prior is still the
// misalignment's spread the innovation gate cannot refuse a gross centroid
// error, and one the marker-pair check cannot see (perpendicular to the pair)
// pulls theta: P shrinks around the wrong value and good markers after it are
// gated. So `gated_markers` innovation-gate refusals among the last
// 2 x gated_markers updates are taken as evidence against the estimate: the
// task rebuilds the calibrator from its state after init() with every marker
// applied since and the gated ones (the recovery log, in their order), drops
// the one whose residual against that consensus is largest while it is above
// the gate, and keeps the rebuilt estimate. The log holds the first
// kRecoveryLogCapacity markers applied after init(); once one does not fit, no
// recovery is possible any more (counted: recovery_log_overflow).
inline constexpr int kRecoveryLogCapacity = 128;  // Table 3 applies 72 in a run
inline constexpr int kMaxGatedMarkers = 8;
// Log entries: the applied markers plus the gated ones of the window.
inline constexpr int kRecoveryLogEntries = kRecoveryLogCapacity + 2 * kMaxGatedMarkers;  // 144 x 160 B = 23 kB
// Drops per recovery, at most; each costs one rebuild (at most
// kRecoveryLogEntries updates) and one residual per entry.
inline constexpr int kMaxRecoveryDrops = kMaxGatedMarkers + 4;
struct RecoveryConfig {
  // Innovation-gate refusals among the last 2 x gated_markers updates (applied
  // or gated) that start a recovery; 0 = off; 0 .. kMaxGatedMarkers. 4: Table 3
  // has two catalogued markers an image, and a wrong estimate there gates one
  // of them an image (the other, seen from the same side, passes). On clean
  // data the gate refuses 1e-6 of the markers.
  int gated_markers{4};
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.gated_markers);
  }
};

// One marker of the recovery log: applied, or gated and still in the window.
struct RecoveryEntry {
  MarkerObservation obs{};
  std::uint32_t update{0};  // RecoveryLog::updates when it was processed
  bool gated{false};
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.obs, s.update, s.gated);
  }
};

// What a recovery needs: the markers processed since init(), in their order.
struct RecoveryLog {
  std::array<RecoveryEntry, kRecoveryLogEntries> entries{};
  int n{0};                // entries in use
  int n_applied{0};        // of which applied (the rest gated, in the window)
  std::uint32_t updates{0};  // updates logged since init() (applied or gated)
  bool overflowed{false};  // an applied marker did not fit: no recovery any more
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.entries, s.n, s.n_applied, s.updates, s.overflowed);
    io.require(s.n >= 0 && s.n <= kRecoveryLogEntries && s.n_applied >= 0 && s.n_applied <= s.n);
  }
};

struct TaskConfig {
  OnboardConfig onboard{};
  EarthOrientationParams eop{};
  int num_trackers{1};  // expected trackers, 1..kMaxTrackers; every one must bracket an exposure
  // Flight defaults: a tracker dropout longer than 1 s or a GPS gap longer than
  // 5 s is not interpolated across; trackers more than 1e-3 rad (~206 arcsec)
  // from their mean are not averaged.
  InterpolationTolerances interpolation{1.0, 5.0, 1e-3};
  // A centroid not resolved by the first tick at or after t_exposure + max_wait_s
  // is rejected (kTimedOut); also the history kept behind the tick.
  double max_wait_s{10.0};
  // An input stamped more than max_lead_s after the tick it arrives for
  // (begin_tick) is rejected (kTooFarAhead): one wild time stamp would otherwise
  // make every later sample of that sensor "out of order". Every sample of tick
  // T is stamped at or before T (sim/playback.hpp), so the bound only has to
  // cover clock offsets between the sensors and the task.
  double max_lead_s{1.0};
  // A GPS fix farther than this from the previous fix (accepted or not)
  // propagated to its time (predict_earth_fixed_position) is refused
  // (kImplausible); fixes further apart than interpolation.max_gps_gap_s are
  // not compared. Comparing with the previous fix received, not the last
  // accepted one, means one wild fix costs itself and the fix after it, and
  // cannot block the stream. 100 m: far above GPS noise (meters) and the
  // prediction's error (under 1 m over 5 s), far below a jump that matters
  // (1 km moves theta by about 5 arcsec). 0 = no check.
  double gps_max_jump_m{100.0};
  // Precession-nutation held this long on a fixed grid (earth_orientation.hpp,
  // 0.038 mas at 60 s); 0 = the full IAU 2006/2000A model at every exposure.
  // 0 .. 3600 s.
  double precession_nutation_hold_s{kPrecessionNutationStepS};
  MarkerPairCheck pair_check{};
  RecoveryConfig recovery{};

  [[nodiscard]] Status validate() const;
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.onboard, s.eop, s.num_trackers, s.interpolation, s.max_wait_s, s.max_lead_s, s.gps_max_jump_m, s.precession_nutation_hold_s,
       s.pair_check, s.recovery);
  }
};

enum class TaskState : std::uint8_t {
  kUninitialised = 0,   // before a successful init(): every input is rejected
  kAwaitingCatalogue,   // initialised, empty catalogue: centroids are unknown markers
  kRunning,             // initialised with a catalogue
};

constexpr const char* to_string(TaskState s) {
  switch (s) {
    case TaskState::kUninitialised: return "uninitialised";
    case TaskState::kAwaitingCatalogue: return "awaiting_catalogue";
    case TaskState::kRunning: return "running";
  }
  return "unknown";
}

// Per input (InputTraits::counters). Sensors: received == accepted +
// rejected_total. Centroids: `accepted` entered the pending buffer; rejected[]
// counts rejections at input and at processing, so received == applied +
// pending + rejected_total (TaskHealth::centroids_applied, centroids_pending).
struct InputCounters {
  std::uint32_t received{0};
  std::uint32_t accepted{0};
  std::uint32_t rejected_total{0};
  std::array<std::uint32_t, kTaskRejectReasonCount> rejected{};

  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.received, s.accepted, s.rejected_total, s.rejected);
  }
};

struct TaskHealth {
  TaskState state{TaskState::kUninitialised};
  InputCounters star_tracker{};
  InputCounters gps{};
  InputCounters centroid{};
  std::uint32_t centroids_applied{0};    // accepted by OnboardCalibrator::update
  std::uint32_t centroids_pending{0};
  std::uint32_t marker_pairs_checked{0};  // pairs tested by the marker-pair check (refusals: kInconsistentPair)
  std::array<std::uint32_t, kStatusCount> core_rejected{};  // kCoreRejected by calib::Status
  std::uint32_t core_unconverged{0};     // OnboardCounters::unconverged
  std::uint32_t ticks{0};                // accepted step() calls
  std::uint32_t ticks_rejected{0};       // step() calls refused (not initialised, NaN, backwards)
  double last_tick_s{0.0};
  std::array<std::int32_t, kMaxTrackers> tracker_buffer_fill{};
  std::int32_t gps_buffer_fill{0};
  std::int32_t catalogue_size{0};
  // The recovery (TaskConfig::recovery). A recovery moves counts: a marker it
  // drops from centroids_applied to centroid.rejected[kRolledBack], a gated
  // marker it readmits from core_rejected[kInnovationGate] to centroids_applied.
  std::uint32_t gated_runs{0};             // windows with gated_markers gated markers: recoveries started
  std::uint32_t recoveries{0};             // of which changed the estimate (a marker dropped or readmitted)
  std::uint32_t recovery_readmitted{0};    // gated markers applied by a recovery
  std::uint32_t recovery_log_overflow{0};  // markers applied that did not fit the recovery log
  std::uint32_t recovery_abandoned{0};     // no consensus within kMaxRecoveryDrops drops (or a calibrator
                                           // error): the estimate kept

  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.state, s.star_tracker, s.gps, s.centroid, s.centroids_applied, s.centroids_pending, s.marker_pairs_checked,
       s.core_rejected,
       s.core_unconverged, s.ticks, s.ticks_rejected, s.last_tick_s, s.tracker_buffer_fill, s.gps_buffer_fill,
       s.catalogue_size, s.gated_runs, s.recoveries, s.recovery_readmitted, s.recovery_log_overflow,
       s.recovery_abandoned);
    io.require(s.state <= TaskState::kRunning);
  }
};

// Snapshot of the calibrator after the last step that called it.
struct CalibrationEstimate {
  double t_s{0.0};                        // exposure time of the last marker processed
  double tick_s{0.0};                     // tick of the step that produced this snapshot
  Vec3 theta_hat{Vec3::Zero()};           // rot_log(C_EK C*_EK^T), rad
  Mat3 C_EK{Mat3::Identity()};            // refined camera-to-tracker DCM
  Mat3 P{Mat3::Identity()};               // covariance of theta_hat, rad^2
  std::uint32_t accepted{0};              // marker updates accepted by the calibrator
  std::uint32_t rejected{0};              // marker updates rejected by the calibrator
  std::uint32_t markers_processed{0};     // accepted + rejected: calls of update()
  std::uint32_t sequence{0};              // 0 = the model after init; +1 per new snapshot

  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.t_s, s.tick_s, s.theta_hat, s.C_EK, s.P, s.accepted, s.rejected, s.markers_processed, s.sequence);
  }
};

class CalibrationTask {
 public:
  // Validates the configuration, resets the calibrator, every buffer, the
  // catalogue, the estimate and the health counters. On error nothing changes.
  Status init(const TaskConfig& config);

  // Replaces the marker catalogue (sorted by id internally). Rejects n < 0,
  // n > kMaxCatalogueEntries, a null pointer with n > 0, duplicate ids
  // (kBadParameter) and non-finite positions (kNonFinite); on error the previous
  // catalogue stays. Requires init().
  Status load_catalogue(const CatalogueEntry* entries, int n);

  // Input checks and buffering only, for every input; kNone when accepted.
  // Every rejection is counted, under the first reason that applies: not
  // initialised, the input's own checks, too far ahead, out of order in its
  // stream (InputOrder), then the input's buffer rules.
  template <InputSample S>
  TaskRejectReason on_input(const S& s) {
    InputCounters& c = InputTraits<S>::counters(health_);
    ++c.received;
    InputOrder<S>& order = std::get<InputOrder<S>>(order_);
    TaskRejectReason r = initialised_ ? check(s) : TaskRejectReason::kNotInitialised;
    if (r == TaskRejectReason::kNone && too_far_ahead(InputTraits<S>::time_of(s))) r = TaskRejectReason::kTooFarAhead;
    if (r == TaskRejectReason::kNone && !order.accepts(s)) r = TaskRejectReason::kOutOfOrder;
    if (r == TaskRejectReason::kNone) r = store(s);
    if (r != TaskRejectReason::kNone) return reject(c, r);
    order.advance(s);
    ++c.accepted;
    return TaskRejectReason::kNone;
  }

  // Announces the tick the inputs that follow arrive for: the next step(tick_s).
  // From here until that step, an input stamped more than max_lead_s after
  // tick_s is refused (kTooFarAhead) and does not advance its stream, so it
  // cannot block the samples after it. Without an announcement (a caller that
  // never calls this) there is no lead check. A non-finite tick_s announces nothing.
  void begin_tick(double tick_s);

  // Advances the task to the sim-clock time tick_time_s (non-decreasing). Refused
  // (and counted in ticks_rejected) before init, for a non-finite or a backwards tick.
  Status step(double tick_time_s);

  [[nodiscard]] const CalibrationEstimate& estimate() const { return estimate_; }
  [[nodiscard]] const TaskHealth& health() const { return health_; }
  // True iff the last step() call produced a new estimate snapshot (the
  // calibrator was called at least once); the DDS layer publishes only then.
  [[nodiscard]] bool has_new_estimate() const { return new_estimate_; }
  [[nodiscard]] std::uint32_t sequence() const { return estimate_.sequence; }
  [[nodiscard]] TaskState state() const { return health_.state; }
  [[nodiscard]] const TaskConfig& config() const { return config_; }
  [[nodiscard]] const OnboardCalibrator& calibrator() const { return calibrator_; }

  // Warm restart (docs/reliability.md): the task's whole state - configuration,
  // catalogue, calibrator, buffers, pending centroids, counters, estimate - as
  // a byte image whose size depends only on the compile-time capacities.
  [[nodiscard]] std::size_t state_size() const;
  // Writes the image; the bytes written, or 0 if `capacity` is below state_size().
  std::size_t save_state(std::uint8_t* out, std::size_t capacity) const;
  // Takes the state of an image written by save_state of the same build. A
  // wrong size or an index out of its range is kBadParameter and leaves the
  // task uninitialised (every input rejected until init()): a cold start.
  Status restore_state(const std::uint8_t* in, std::size_t size);

  // TaskHealth stays last: tests/ground/test_warm_restart.cpp forges its first byte.
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.config_, s.calibrator_, s.initialised_, s.order_, s.trackers_, s.gps_, s.gps_anchor_, s.have_gps_anchor_,
       s.pending_, s.n_pending_,
       s.last_resolved_, s.have_resolved_, s.catalogue_, s.n_catalogue_, s.cji_, s.cji_t_, s.have_cji_, s.q_, s.q_t_, s.have_q_, s.have_tick_,
       s.next_tick_s_, s.have_next_tick_, s.new_estimate_, s.estimate_, s.recovery_, s.health_);
    io.require(s.n_pending_ >= 0 && s.n_pending_ <= kMaxPendingCentroids && s.n_catalogue_ >= 0 &&
               s.n_catalogue_ <= kMaxCatalogueEntries);
  }

 private:
  void forget_state();
  void clear_recovery_log();
  TaskRejectReason reject(InputCounters& c, TaskRejectReason r);
  [[nodiscard]] bool too_far_ahead(double t) const;
  // Per input: its own checks (before the common time checks of on_input), and
  // its buffer (after them; also the level reported in TaskHealth).
  [[nodiscard]] TaskRejectReason check(const StarTrackerSample& s) const;
  [[nodiscard]] TaskRejectReason check(const GpsFix& g) const;
  [[nodiscard]] TaskRejectReason check(const MarkerCentroid& m) const;
  TaskRejectReason store(const StarTrackerSample& s);
  TaskRejectReason store(const GpsFix& g);
  [[nodiscard]] bool gps_plausible(const GpsFix& g) const;
  TaskRejectReason store(const MarkerCentroid& m);
  void reject_pending(TaskRejectReason r, const MarkerCentroid& c);
  void mark_resolved(const MarkerCentroid& c);
  const CatalogueEntry* find_marker(std::uint32_t id) const;
  const Mat3& C_JI_at(double t);
  bool resolve_pending(double tick);
  [[nodiscard]] int image_end(int first) const;
  bool gather_image(int first, int end, double tick, const TrackerSpan* spans, int n_gps);
  void check_marker_pairs();
  void refuse_worst_markers();
  bool apply_image(int first);
  void log_update(const MarkerObservation& obs, bool gated);
  void forget_old_gated();
  void recover();
  int keep_list(bool applied_only);
  bool find_consensus();
  void settle_recovery();
  void readmit();
  void compact_recovery_log();
  void drop_gated_entries();
  void refresh_levels();
  void take_snapshot(double tick);

  TaskConfig config_{};
  OnboardCalibrator calibrator_{};
  bool initialised_{false};

  PerInput<InputOrder> order_{};  // last accepted time of every input stream
  std::array<RingBuffer<StarTrackerSample, kTrackerBufferCapacity>, kMaxTrackers> trackers_{};
  RingBuffer<GpsFix, kGpsBufferCapacity> gps_{};
  GpsFix gps_anchor_{};  // the previous fix that reached store(): what the next one is compared with
  bool have_gps_anchor_{false};

  // Pending centroids, kept sorted by CentroidKey (exposure, image, marker).
  std::array<MarkerCentroid, kMaxPendingCentroids> pending_{};
  int n_pending_{0};
  MarkerCentroid last_resolved_{};  // key of the last centroid taken out of pending_
  bool have_resolved_{false};

  std::array<CatalogueEntry, kMaxCatalogueEntries> catalogue_{};
  int n_catalogue_{0};

  // itrs_from_gcrs(eop, t) for the last exposure time (markers of one image share it).
  Mat3 cji_{Mat3::Identity()};
  double cji_t_{0.0};
  bool have_cji_{false};
  // celestial_to_intermediate at the grid time q_t_ (the part of C_JI held a minute).
  Mat3 q_{Mat3::Identity()};
  double q_t_{0.0};
  bool have_q_{false};

  bool have_tick_{false};
  double next_tick_s_{0.0};  // begin_tick's announcement, valid while have_next_tick_
  bool have_next_tick_{false};
  bool new_estimate_{false};
  CalibrationEstimate estimate_{};
  TaskHealth health_{};

  // Working copy of one image's markers in resolve_pending (not state: filled
  // before every use, never carried from one step to the next).
  struct ImageGroup {
    std::array<MarkerObservation, kMaxPairCheckMarkers> obs{};
    std::array<TaskRejectReason, kMaxPairCheckMarkers> reason{};
    std::array<std::array<bool, kMaxPairCheckMarkers>, kMaxPairCheckMarkers> fails{};
    int n{0};
  };
  ImageGroup group_{};

  RecoveryLog recovery_{};
  // Working copies of one recovery (not state: filled before every use):
  // which log entries are kept, and the kept ones in order for rebuild().
  struct RecoveryScratch {
    std::array<bool, kRecoveryLogEntries> keep{};
    std::array<const MarkerObservation*, kRecoveryLogEntries> kept{};
  };
  RecoveryScratch recovery_scratch_{};
};

// Hands every sample to task.on_input(): the sink of sim::deliver_until for the
// in-process replay (ground::replay_task) and the benchmarks, and what
// calib-task feeds its staged samples through (each tick after begin_tick).
struct TaskSink {
  CalibrationTask& task;
  template <InputSample S>
  void operator()(const S& s) const {
    (void)task.on_input(s);
  }
};

}  // namespace calib
