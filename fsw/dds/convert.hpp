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
#include "calib/task/onboard_tuning.hpp"

namespace calib::dds {

void mat3_to(const Mat3& m, double* out9);
Mat3 mat3_from(const double* in9);
void vec3_to(const Vec3& v, double* out3);
Vec3 vec3_from(const double* in3);

// ---- sensors
void to_msg(const StarTrackerSample& s, std::uint32_t run_id, std::uint32_t seq, calib_msg_StarTrackerAttitude& m);
void to_msg(const GpsFix& g, std::uint32_t run_id, std::uint32_t seq, calib_msg_GpsFix& m);
void to_msg(const MarkerCentroid& c, std::uint32_t run_id, std::uint32_t seq, calib_msg_MarkerCentroid& m);
StarTrackerSample from_msg(const calib_msg_StarTrackerAttitude& m);
GpsFix from_msg(const calib_msg_GpsFix& m);
MarkerCentroid from_msg(const calib_msg_MarkerCentroid& m);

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
  std::uint32_t catalogue_count{0};      // entries of the run's MarkerCatalogue
};

// scenario may be null; it is truncated to the message's bound.
void to_msg(const RunSetup& s, std::uint32_t run_id, const char* scenario, calib_msg_CalibrationConfig& m);
// kNonFinite / kBadParameter for values that cannot be a configuration; the
// full check is CalibrationTask::init.
Status from_msg(const calib_msg_CalibrationConfig& m, RunSetup& out);
TaskConfig task_config(const RunSetup& s);

// ---- catalogue
// kBadParameter if n < 0 or n > calib_msg_MAX_CATALOGUE.
Status to_msg(const CatalogueEntry* entries, int n, std::uint32_t run_id, calib_msg_MarkerCatalogue& m);
// Number of entries written to out (<= capacity), or -1 if the message's count
// exceeds the message bound or the capacity.
int from_msg(const calib_msg_MarkerCatalogue& m, CatalogueEntry* out, int capacity);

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
};
void to_msg(const TaskHealth& h, const LinkHealth& link, calib_msg_TaskHealth& m);

}  // namespace calib::dds
