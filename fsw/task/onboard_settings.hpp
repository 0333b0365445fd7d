#pragma once
// The settings of a run's onboard filter and task checks beyond what the
// sensor specification gives them (make_onboard_config): the innovation gate,
// the time update of a moving theta (docs/tracking.md), the marker-pair gate
// and the recovery. They travel in the config topic (dds::RunSetup) and in a
// data set's [onboard] table (docs/data-format.md), and one function makes a
// TaskConfig of them, so calib-task, calib-sim --replay and the ground tool's
// replay of a data set run the same filter.
#include "calib/core/earth_orientation.hpp"
#include "calib/core/onboard_calibrator.hpp"
#include "calib/task/calibration_task.hpp"
#include "calib/task/onboard_tuning.hpp"

namespace calib {

struct OnboardSettings {
  double gate_nis{OnboardTuning{}.gate_nis};  // the innovation gate (0 = off)
  Vec3 theta_random_walk{Vec3::Zero()};       // rad^2/s per axis, the time update of theta (0 = constant)
  // Motion states (docs/tracking.md section 2, MotionModel); all zero = none.
  int harmonics{0};                           // harmonics carried per axis, 0..kMaxMotionHarmonics
  double harmonic_period_s{0.0};              // the orbital period
  double harmonic_sigma_rad{0.0};             // prior sigma of each cosine and sine coefficient
  double theta_rate_sigma_rad_per_s{0.0};     // prior sigma of a rate state
  double pair_gate{MarkerPairCheck{}.gate};   // the marker-pair angle check (0 = off)
  int recovery_gated_markers{RecoveryConfig{}.gated_markers};  // the recovery (0 = off), 0..kMaxGatedMarkers

  // Every field bit for bit as the flight defaults (what a data set without
  // an [onboard] table stands for).
  [[nodiscard]] bool is_default() const;
};

// Closed interval [lo, hi]; NaN is outside.
struct Range {
  double lo;
  double hi;
  [[nodiscard]] constexpr bool contains(double v) const { return v >= lo && v <= hi; }
};

// The physical range of each setting (docs/dds.md "Rogue writers"). calib-task
// refuses a configuration outside them from the wire (dds::from_msg) and the
// data-set reader an [onboard] table outside them, so a replay of a data set
// runs only what the task would take.
struct OnboardLimits {
  Range gate_nis{0.0, 1e4};                        // 0 = off; 27.6 is a false alarm in 10^6
  Range theta_random_walk_rad2_per_s{0.0, 1e-10};  // 0 = constant; 1e-10 is 124 arcsec/sqrt(hour)
  Range pair_gate{0.0, kMaxPairGate};              // 0 = off; 23.9 is a false alarm in 10^6 pairs
  Range harmonic_period_s{0.0, 1e6};               // and at least kMinHarmonicPeriodS with motion states on
  Range harmonic_sigma_rad{0.0, 1e-3};             // 0 = none; 1e-3 is 206 arcsec
  Range theta_rate_sigma_rad_per_s{0.0, 1e-8};     // 0 = none; 1e-8 is 178 arcsec/day
};
inline constexpr OnboardLimits kOnboardLimits{};
// The shortest harmonic period accepted with motion states on: a low orbit's
// is ~5300 s; the phase of anything much shorter is lost between passes.
inline constexpr double kMinHarmonicPeriodS = 600.0;

// Every field bit for bit the same (-0 is not 0: a replay must send the same bits).
bool same_bits(const OnboardSettings& a, const OnboardSettings& b);

// The TaskConfig of a run: the onboard filter tuned from the sensor
// specification (make_onboard_config), then `settings`; flight defaults for
// everything else.
TaskConfig make_task_config(const SensorNoise& noise, const CameraModel& camera, const Mat3& C_EK_model,
                            const EarthOrientationParams& eop, int n_trackers, const OnboardSettings& settings);

}  // namespace calib
