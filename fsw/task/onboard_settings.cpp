#include "calib/task/onboard_settings.hpp"

#include <cstring>

namespace calib {

bool same_bits(const OnboardSettings& a, const OnboardSettings& b) {
  const auto same = [](const auto& x, const auto& y) { return std::memcmp(&x, &y, sizeof x) == 0; };
  return same(a.gate_nis, b.gate_nis) && same(a.theta_random_walk, b.theta_random_walk) && a.harmonics == b.harmonics &&
         same(a.harmonic_period_s, b.harmonic_period_s) && same(a.harmonic_sigma_rad, b.harmonic_sigma_rad) &&
         same(a.theta_rate_sigma_rad_per_s, b.theta_rate_sigma_rad_per_s) && same(a.pair_gate, b.pair_gate) &&
         a.recovery_gated_markers == b.recovery_gated_markers;
}

bool OnboardSettings::is_default() const { return same_bits(*this, OnboardSettings{}); }

TaskConfig make_task_config(const SensorNoise& noise, const CameraModel& camera, const Mat3& C_EK_model,
                            const EarthOrientationParams& eop, int n_trackers, const OnboardSettings& settings) {
  TaskConfig c;  // flight defaults for everything the settings do not name
  OnboardTuning tuning;
  tuning.gate_nis = settings.gate_nis;
  c.onboard = make_onboard_config(noise, camera, C_EK_model, tuning);
  c.onboard.theta_random_walk = settings.theta_random_walk;
  c.onboard.motion = MotionModel{settings.harmonic_period_s, 0.0, settings.harmonics, settings.harmonic_sigma_rad,
                                 settings.theta_rate_sigma_rad_per_s};
  c.eop = eop;
  c.num_trackers = n_trackers;
  c.pair_check.gate = settings.pair_gate;
  c.pair_check.noise = pair_angle_noise(noise);
  c.recovery.gated_markers = settings.recovery_gated_markers;
  return c;
}

}  // namespace calib
