#include "calib/sim/sensor_noise.hpp"

#include <cmath>

namespace calib::sim {

SensorNoise sensor_noise(const ScenarioConfig& cfg) {
  SensorNoise n;
  n.star_tracker_sigma_rad = cfg.star_tracker.sigma_rad / std::sqrt(static_cast<double>(cfg.star_tracker.count));
  n.gps_sigma_m = cfg.gps.position_sigma_m;
  n.catalogue_sigma_m = cfg.catalogue.enabled ? cfg.catalogue.sigma_per_axis_m : 0.0;
  n.image_sigma_m = cfg.camera.reading_error_halfwidth_m / std::sqrt(3.0);
  n.focal_rel_sigma = cfg.camera.focal_length_rel_sigma;
  return n;
}

}  // namespace calib::sim
