#pragma once
// Topic <-> flight-core conversions, all in one place. Values are copied bit
// for bit (doubles stay doubles), so a sample that crosses DDS is exactly the
// in-process value: the SIL run and the in-process replay see the same inputs.
// DCMs: m[3*i + j] = C(i, j). Quaternions: [w, x, y, z].
#include <cstdint>

#include "calib_topics.h"
#include "calib/core/camera.hpp"
#include "calib/core/earth_orientation.hpp"
#include "calib/core/sensor_samples.hpp"
#include "calib/core/status.hpp"
#include "calib/core/types.hpp"
#include "calib/dds/protocol.hpp"
#include "calib/task/calibration_task.hpp"
#include "calib/task/onboard_settings.hpp"
#include "calib/task/onboard_tuning.hpp"

namespace calib::dds {

void mat3_to(const Mat3& m, double* out9);
Mat3 mat3_from(const double* in9);
void vec3_to(const Vec3& v, double* out3);
Vec3 vec3_from(const double* in3);

// ---- sensors
void to_msg(const StarTrackerSample& s, std::uint32_t run_id, std::uint32_t seq, calib_msg_StarTrackerAttitude& m);
void to_msg(const GpsFix& g, std::uint32_t run_id, std::uint32_t seq, calib_msg_GpsFix& m);
StarTrackerSample from_msg(const calib_msg_StarTrackerAttitude& m);
GpsFix from_msg(const calib_msg_GpsFix& m);
// Centroids travel in batches (CentroidBatch): one entry each.
void to_msg(const MarkerCentroid& c, calib_msg_MarkerCentroid& entry);
MarkerCentroid from_msg(const calib_msg_MarkerCentroid& entry);
// The valid entries of a batch (its count), or 0 for a batch no sim sends:
// a count outside 1..MAX_BATCH_CENTROIDS.
int valid_entries(const calib_msg_CentroidBatch& m);

// ---- run set-up (CalibrationConfig): what the task is given a priori. The
// task builds its TaskConfig from it with task_config(); the flight defaults
// (interpolation tolerances, max_wait_s, max_lead_s, OnboardTuning) are the
// task's own and do not travel.
struct RunSetup {
  CameraModel camera{};                  // model camera, f*
  Mat3 C_EK_model{Mat3::Identity()};     // C*_EK
  EarthOrientationParams eop{};
  int n_trackers{1};
  SensorNoise noise{};                   // specification the onboard filter is tuned from
  OnboardSettings onboard{};             // gates, moving-theta tuning, recovery (flight defaults)
  std::uint32_t catalogue_count{0};      // entries of the run's MarkerCatalogue
};

// The physical range of every configuration field (docs/dds.md "Rogue
// writers"): a config from the wire outside them is refused before it reaches
// the task, so a rogue (or a broken sim) cannot tune the onboard filter into
// nonsense. Wide enough for any Earth-observation camera of this kind; the
// task's own checks (CalibrationTask::init: C*_EK a rotation within 1e-9,
// positive prior, ...) come on top.
struct ConfigLimits {
  Range focal_length_m{0.01, 50.0};
  Range half_width_m{1e-4, 1.0};                      // and at most focal_length (field of view <= 90 deg)
  Range epoch_jd_utc{2440587.5, 2488069.5};           // 1970-01-01 .. 2100-01-01
  Range tai_minus_utc_s{0.0, 100.0};                  // 10 s in 1972, 37 s since 2017
  Range ut1_minus_utc_s{-1.0, 1.0};                   // kept within 0.9 s by leap seconds
  Range polar_motion_rad{-2.0 * kRadPerArcsec, 2.0 * kRadPerArcsec};  // xp, yp: below 1 arcsec in the record
  Range star_tracker_sigma_rad{0.0, 1e-3};            // per axis, about 206 arcsec
  Range gps_sigma_m{0.0, 100.0};
  Range catalogue_sigma_m{0.0, 100.0};
  Range image_sigma_m{0.0, 1e-4};                     // 100 um on the focal plane, ~10 pixels
  Range focal_rel_sigma{0.0, 0.05};
  OnboardLimits onboard{};                            // the [onboard] settings' (onboard_settings.hpp)
  Range marker_radius_m{6.35e6, 6.39e6};              // |r_J| of a catalogue marker: on the Earth's surface
};
inline constexpr ConfigLimits kConfigLimits{};

// scenario may be null; it is truncated to the message's bound.
void to_msg(const RunSetup& s, std::uint32_t run_id, const char* scenario, calib_msg_CalibrationConfig& m);
// kNonFinite / kBadParameter for values that cannot be a configuration (a
// field outside kConfigLimits, n_trackers outside [1, kMaxTrackers],
// catalogue_count over the bound); then *refused (if not null) names the
// field. The rest of the check is CalibrationTask::init.
Status from_msg(const calib_msg_CalibrationConfig& m, RunSetup& out, const char** refused = nullptr);
TaskConfig task_config(const RunSetup& s);
// Every field equal (doubles bit for bit): a repeat, not a change of the run.
bool same_content(const calib_msg_CalibrationConfig& a, const calib_msg_CalibrationConfig& b);

// ---- catalogue
// kBadParameter if n < 0 or n > calib_msg_MAX_CATALOGUE.
Status to_msg(const CatalogueEntry* entries, int n, std::uint32_t run_id, calib_msg_MarkerCatalogue& m);
// Number of entries written to out (<= capacity), or -1 (then *refused, if
// not null, says why) if the message's count exceeds the message bound or the
// capacity, or a position is not on the Earth's surface
// (kConfigLimits.marker_radius_m).
int from_msg(const calib_msg_MarkerCatalogue& m, CatalogueEntry* out, int capacity, const char** refused = nullptr);
// Same run, same entries (positions bit for bit).
bool same_content(const calib_msg_MarkerCatalogue& a, const calib_msg_MarkerCatalogue& b);

// ---- estimate
void to_msg(const CalibrationEstimate& e, std::uint32_t run_id, std::uint32_t tick_seq,
            calib_msg_CalibrationEstimate& m);
CalibrationEstimate from_msg(const calib_msg_CalibrationEstimate& m);

// ---- health: the task's counters plus the DDS layer's.
struct LinkHealth {
  std::uint32_t run_id{0};
  std::uint32_t seq{0};
  LinkState state{LinkState::kWaitingConfig};
  bool end_of_run{false};
  std::uint32_t last_tick_seq{0};
  double seconds_since_tick{0.0};
  std::uint32_t estimate_sequence{0};
  std::uint32_t ticks_incomplete{0};
  std::uint32_t rejected[kLinkRejectReasonCount]{};
  std::uint32_t input_writers_matched{0};
  std::uint32_t estimate_readers{0};
  // Warm restart (calib/app/checkpoint_store.hpp).
  std::uint8_t checkpoint_load{0};
  std::uint32_t resumed_at_tick{0};
  std::uint32_t checkpoint_writes{0};
  std::uint32_t checkpoint_write_errors{0};
};
void to_msg(const TaskHealth& h, const LinkHealth& link, calib_msg_TaskHealth& m);

}  // namespace calib::dds
