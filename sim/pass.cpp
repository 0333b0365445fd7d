#include "calib/sim/pass.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace calib::sim {

std::vector<double> exposure_offsets(const ImagingConfig& cfg) {
  std::vector<double> o(static_cast<std::size_t>(cfg.images_per_pass), 0.0);
  for (int i = 1; i < cfg.images_per_pass; ++i) {
    // image i+1 follows image i; the gap sits after image gap_after_image.
    o[i] = o[i - 1] + cfg.interval_s + (i == cfg.gap_after_image ? cfg.extra_gap_s : 0.0);
  }
  return o;
}

std::vector<double> exposure_times(const ImagingConfig& cfg, double t_closest_s) {
  std::vector<double> t = exposure_offsets(cfg);
  const double centred_first = t_closest_s - 0.5 * t.back();
  const double first = std::round(centred_first / cfg.exposure_grid_s) * cfg.exposure_grid_s;
  for (double& ti : t) ti += first;
  return t;
}

std::vector<double> sample_times(double rate_hz, double t0_s, double t1_s) {
  std::vector<double> t;
  const auto j0 = static_cast<long long>(std::ceil(t0_s * rate_hz));
  const auto j1 = static_cast<long long>(std::floor(t1_s * rate_hz));
  for (long long j = j0; j <= j1; ++j) t.push_back(static_cast<double>(j) / rate_hz);
  return t;
}

double required_orbit_span(const ScenarioConfig& cfg) {
  double t_max = 0.0;
  for (const AreaConfig& a : cfg.areas) t_max = std::max(t_max, nominal_pass_time(a, cfg.orbit));
  const double half_pass = 0.5 * exposure_offsets(cfg.imaging).back();
  const double margin = std::max(cfg.star_tracker.margin_s, cfg.gps.margin_s);
  // Slack: the closest approach of an off-track area differs from the nominal
  // time by seconds; 10 min covers any sane cross-track offset.
  return t_max + half_pass + margin + cfg.imaging.exposure_grid_s + 600.0;
}

namespace {

std::vector<EarthFixedState> states_at(const std::vector<double>& times, const ScenarioConfig& cfg,
                                       const Orbit& orbit) {
  std::vector<EarthFixedState> s;
  s.reserve(times.size());
  for (double t : times) s.push_back(earth_fixed_state(cfg.eop, orbit, t));
  return s;
}

bool all_on_grid(const std::vector<double>& exposures, const std::vector<double>& grid) {
  return std::all_of(exposures.begin(), exposures.end(), [&](double t) {
    return std::binary_search(grid.begin(), grid.end(), t);
  });
}

}  // namespace

PassGeometry build_pass(const Area& area, const ScenarioConfig& cfg, const Orbit& orbit) {
  PassGeometry p;
  p.area = area;
  p.exposure_t = exposure_times(cfg.imaging, area.t_closest_s);
  for (int n = 1; n <= cfg.imaging.images_per_pass; ++n) {
    p.yaw_rad.push_back(n <= cfg.imaging.gap_after_image ? cfg.imaging.yaw_rad : -cfg.imaging.yaw_rad);
  }
  const double t0 = p.exposure_t.front(), t1 = p.exposure_t.back();
  const double margin = std::max(cfg.star_tracker.margin_s, cfg.gps.margin_s);
  if (t0 - margin < 0.0 || t1 + margin > orbit.t_end()) {
    throw std::invalid_argument("area '" + area.name +
                                "': the pass starts before the epoch or ends after the orbit; "
                                "move it with revolution / arg_latitude_deg / pass_time_s");
  }
  const std::vector<double> tt =
      sample_times(cfg.star_tracker.rate_hz, t0 - cfg.star_tracker.margin_s, t1 + cfg.star_tracker.margin_s);
  const std::vector<double> tg = sample_times(cfg.gps.rate_hz, t0 - cfg.gps.margin_s, t1 + cfg.gps.margin_s);
  p.exposures = states_at(p.exposure_t, cfg, orbit);
  p.tracker = states_at(tt, cfg, orbit);
  p.gps = states_at(tg, cfg, orbit);
  p.exposures_on_tracker_grid = all_on_grid(p.exposure_t, tt);
  p.exposures_on_gps_grid = all_on_grid(p.exposure_t, tg);
  return p;
}

}  // namespace calib::sim
