#include "calib/sim/config.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>

namespace calib::sim {

ScenarioConfig::ScenarioConfig() {
  for (int k = 1; k <= markers.grid_size * markers.grid_size; ++k) markers.reported.push_back(k);
}

namespace {

// Messages use the TOML key names so a user can find the line to fix.
[[noreturn]] void fail(const std::string& key, const std::string& what) {
  throw std::invalid_argument(key + ": " + what);
}

void require(bool ok, const std::string& key, const std::string& what, double got) {
  if (!ok || !std::isfinite(got)) {
    std::ostringstream s;
    s << "expected " << what << ", got " << got;
    fail(key, s.str());
  }
}

void positive(double v, const std::string& key) { require(v > 0.0, key, "a finite value > 0", v); }
// lo < v <= hi: the upper limits keep a scenario's sample and step counts to
// what a run can hold in memory (docs: sim/README.md, "Limits").
void in_range(double v, double lo_excl, double hi, const std::string& key, const std::string& unit) {
  std::ostringstream what;
  what << lo_excl << " < value <= " << hi << unit;
  require(v > lo_excl && v <= hi, key, what.str(), v);
}
void non_negative(double v, const std::string& key) {
  require(v >= 0.0, key, "a finite value >= 0", v);
}

void marker_list(const std::vector<int>& list, int n_markers, const std::string& key) {
  std::set<int> seen;
  for (int k : list) {
    if (k < 1 || k > n_markers) {
      fail(key, "marker number " + std::to_string(k) + " outside 1.." + std::to_string(n_markers));
    }
    if (!seen.insert(k).second) fail(key, "marker number " + std::to_string(k) + " listed twice");
  }
}

void validate_epoch(const EarthOrientationParams& eop) {
  positive(eop.epoch_jd_utc, "epoch.jd_utc");
  require(std::isfinite(eop.tai_minus_utc_s), "epoch.tai_minus_utc_s", "a finite value",
          eop.tai_minus_utc_s);
  require(std::abs(eop.ut1_minus_utc_s) <= 1.0, "epoch.ut1_minus_utc_s", "|value| <= 1 s",
          eop.ut1_minus_utc_s);
  require(std::abs(eop.xp_rad) < 1e-5, "epoch.xp_arcsec", "|value| < 2 arcsec", eop.xp_rad);
  require(std::abs(eop.yp_rad) < 1e-5, "epoch.yp_arcsec", "|value| < 2 arcsec", eop.yp_rad);
}

void validate_orbit(const OrbitConfig& orbit) {
  require(orbit.altitude_m >= 150e3 && orbit.altitude_m <= 3000e3, "orbit.altitude_km",
          "150..3000 km", orbit.altitude_m / 1e3);
  require(orbit.inclination_rad >= 0.0 && orbit.inclination_rad <= kPi, "orbit.inclination_deg",
          "0..180 deg", orbit.inclination_rad / kRadPerDeg);
  require(std::isfinite(orbit.raan_rad), "orbit.raan_deg", "a finite value", orbit.raan_rad);
  require(std::isfinite(orbit.arg_latitude_rad), "orbit.arg_latitude_deg", "a finite value",
          orbit.arg_latitude_rad);
  require(orbit.step_s >= 0.01 && orbit.step_s <= 60.0, "orbit.integration_step_s", "0.01 s <= step <= 60 s",
          orbit.step_s);
}

// Returns the area names.
std::set<std::string> validate_areas(const std::vector<AreaConfig>& areas) {
  if (areas.empty()) fail("area", "at least one [[area]] is required");
  std::set<std::string> names;
  for (std::size_t i = 0; i < areas.size(); ++i) {
    const AreaConfig& a = areas[i];
    const std::string key = "area[" + std::to_string(i) + "]";
    if (a.name.empty()) fail(key + ".name", "expected a non-empty string");
    if (!names.insert(a.name).second) fail(key + ".name", "area name '" + a.name + "' used twice");
    require(std::abs(a.cross_track_m) <= 1000e3, key + ".cross_track_km", "|value| <= 1000 km",
            a.cross_track_m / 1e3);
    require(a.revolution >= 0 && a.revolution <= 1000, key + ".revolution", "0..1000", a.revolution);
    require(std::isfinite(a.arg_latitude_rad), key + ".arg_latitude_deg", "a finite value",
            a.arg_latitude_rad);
    if (a.pass_time_s) {
      require(*a.pass_time_s >= 120.0 && *a.pass_time_s <= 10.0 * 86400.0, key + ".pass_time_s",
              "120 s .. 10 days after the epoch", *a.pass_time_s);
    }
  }
  return names;
}

void validate_markers(const MarkerConfig& markers) {
  require(markers.grid_size >= 2 && markers.grid_size <= 9, "markers.grid_size", "2..9",
          markers.grid_size);
  positive(markers.grid_side_m, "markers.grid_side_km");
  const int n_markers = markers.grid_size * markers.grid_size;
  marker_list(markers.reported, n_markers, "markers.reported");
  marker_list(markers.for_calibration, n_markers, "markers.for_calibration");
  for (int k : markers.for_calibration) {
    if (std::find(markers.reported.begin(), markers.reported.end(), k) == markers.reported.end()) {
      fail("markers.for_calibration", "marker " + std::to_string(k) + " is not in markers.reported");
    }
  }
  // The aim point is the midpoint of markers 1 and n^2, which always exist.
}

void validate_imaging(const ImagingConfig& imaging) {
  require(imaging.images_per_pass >= 1 && imaging.images_per_pass <= 99, "imaging.images_per_pass",
          "1..99", imaging.images_per_pass);
  in_range(imaging.interval_s, 0.0, 600.0, "imaging.interval_s", " s");
  require(imaging.gap_after_image >= 0 && imaging.gap_after_image <= imaging.images_per_pass,
          "imaging.gap_after_image", "0..images_per_pass", imaging.gap_after_image);
  require(imaging.extra_gap_s >= 0.0 && imaging.extra_gap_s <= 3600.0, "imaging.extra_gap_s", "0..3600 s",
          imaging.extra_gap_s);
  require(std::abs(imaging.yaw_rad) <= 0.5 * kPi, "imaging.yaw_deg", "|value| <= 90 deg",
          imaging.yaw_rad / kRadPerDeg);
  non_negative(imaging.pointing_sigma_m, "imaging.pointing_sigma_m");
  in_range(imaging.exposure_grid_s, 0.0, 60.0, "imaging.exposure_grid_s", " s");
}

void validate_camera(const CameraConfig& camera) {
  positive(camera.focal_length_m, "camera.focal_length_m");
  positive(camera.half_width_x_m, "camera.half_width_x_m");
  positive(camera.half_width_y_m, "camera.half_width_y_m");
  require(camera.focal_length_rel_sigma >= 0.0 && camera.focal_length_rel_sigma < 0.1,
          "camera.focal_length_sigma_percent", "0 <= value < 10 %",
          camera.focal_length_rel_sigma * 100.0);
  non_negative(camera.reading_error_halfwidth_m, "camera.reading_error_halfwidth_m");
  require(camera.C_EK_model_rotation.allFinite(), "camera.c_ek_model_rotation_arcsec",
          "finite values", camera.C_EK_model_rotation.norm());
}

void validate_motion(const MotionConfig& m) {
  const std::string k = "misalignment.motion.";
  for (int i = 0; i < 3; ++i) {
    require(std::abs(m.rate_rad_per_s(i)) * 86400.0 <= 3600.0 * kRadPerArcsec, k + "rate_arcsec_per_day",
            "|value| <= 3600 arcsec/day", m.rate_rad_per_s(i) * 86400.0 / kRadPerArcsec);
    for (const auto& [v, key] : {std::pair{m.amplitude1_rad(i), "harmonic1_amplitude_arcsec"},
                                 std::pair{m.amplitude2_rad(i), "harmonic2_amplitude_arcsec"}}) {
      require(v >= 0.0 && v <= 3600.0 * kRadPerArcsec, k + key, "0..3600 arcsec", v / kRadPerArcsec);
    }
    for (const auto& [v, key] : {std::pair{m.phase1_rad(i), "harmonic1_phase_deg"},
                                 std::pair{m.phase2_rad(i), "harmonic2_phase_deg"}}) {
      require(std::isfinite(v), k + key, "a finite value", v);
    }
    non_negative(m.random_walk_rad2_per_s(i), k + "random_walk_arcsec_per_sqrt_hour");
  }
  require(m.period_s == 0.0 || (m.period_s >= 600.0 && m.period_s <= 86400.0), k + "period_s",
          "0 (the orbital period) or 600..86400 s", m.period_s);
  require(m.random_walk_step_s >= 0.1 && m.random_walk_step_s <= 600.0, k + "random_walk_step_s", "0.1..600 s",
          m.random_walk_step_s);
}

void validate_sensors(const MisalignmentConfig& misalignment, const StarTrackerConfig& star_tracker,
                      const GpsConfig& gps) {
  require(misalignment.sigma_theta_rad >= 0.0 && misalignment.sigma_theta_rad <= 5.0 * kRadPerDeg,
          "misalignment.sigma_theta_arcmin", "0..300 arcmin",
          misalignment.sigma_theta_rad / kRadPerArcmin);
  validate_motion(misalignment.motion);

  require(star_tracker.count >= 1 && star_tracker.count <= 16, "star_tracker.count", "1..16",
          star_tracker.count);
  in_range(star_tracker.rate_hz, 0.0, 100.0, "star_tracker.rate_hz", " Hz");
  for (int i = 0; i < 3; ++i) non_negative(star_tracker.sigma_rad(i), "star_tracker.sigma_arcsec");
  require(star_tracker.margin_s >= 0.0 && star_tracker.margin_s <= 600.0, "star_tracker.margin_s", "0..600 s",
          star_tracker.margin_s);

  in_range(gps.rate_hz, 0.0, 100.0, "gps.rate_hz", " Hz");
  non_negative(gps.position_sigma_m, "gps.position_sigma_m");
  non_negative(gps.velocity_sigma_m_per_s, "gps.velocity_sigma_m_per_s");
  require(gps.margin_s >= 0.0 && gps.margin_s <= 600.0, "gps.margin_s", "0..600 s", gps.margin_s);
}

// The samples a pass holds stay below kMaxSamplesPerPass (a sim run keeps a
// pass in memory): rate x count x (pass duration + both margins).
constexpr double kMaxSamplesPerPass = 2e6;

void validate_samples_per_pass(const ImagingConfig& imaging, const StarTrackerConfig& star_tracker,
                               const GpsConfig& gps) {
  const double pass_s = (imaging.images_per_pass - 1) * imaging.interval_s + imaging.extra_gap_s;
  const double tracker = star_tracker.rate_hz * star_tracker.count * (pass_s + 2.0 * star_tracker.margin_s);
  const double fixes = gps.rate_hz * (pass_s + 2.0 * gps.margin_s);
  std::ostringstream limit;
  limit << "at most " << kMaxSamplesPerPass << " samples per pass (rate x count x pass length)";
  require(tracker <= kMaxSamplesPerPass, "star_tracker.rate_hz", limit.str(), tracker);
  require(fixes <= kMaxSamplesPerPass, "gps.rate_hz", limit.str(), fixes);
}

void validate_referencing(const ReferencingConfig& referencing, const std::set<std::string>& area_names,
                          int n_markers) {
  if (area_names.count(referencing.area) == 0) {
    fail("referencing.area", "area '" + referencing.area + "' is not one of the [[area]] names");
  }
  require(referencing.object >= 1 && referencing.object <= n_markers, "referencing.object",
          "a marker number 1..grid_size^2", referencing.object);
}

}  // namespace

void ScenarioConfig::validate() const {
  // A standard deviation needs two variants; the command line's --runs has the same range.
  require(runs >= 2 && runs <= 100000, "runs", "2..100000", runs);
  validate_epoch(eop);
  validate_orbit(orbit);
  const std::set<std::string> area_names = validate_areas(areas);
  validate_markers(markers);
  validate_imaging(imaging);
  validate_camera(camera);
  validate_sensors(misalignment, star_tracker, gps);
  validate_samples_per_pass(imaging, star_tracker, gps);
  const int n_markers = markers.grid_size * markers.grid_size;
  marker_list(catalogue.markers, n_markers, "catalogue.markers");
  if (catalogue.enabled && catalogue.markers.empty()) {
    fail("catalogue.markers", "the catalogue is enabled but lists no marker (set enabled = false for unknown markers)");
  }
  non_negative(catalogue.sigma_per_axis_m, "catalogue.sigma_3d_rms_m");
  validate_referencing(referencing, area_names, n_markers);
}

ScenarioConfig noise_free(ScenarioConfig cfg) {
  cfg.imaging.pointing_sigma_m = 0.0;
  cfg.camera.focal_length_rel_sigma = 0.0;
  cfg.camera.reading_error_halfwidth_m = 0.0;
  cfg.misalignment.sigma_theta_rad = 0.0;
  cfg.star_tracker.sigma_rad.setZero();
  cfg.gps.position_sigma_m = 0.0;
  cfg.gps.velocity_sigma_m_per_s = 0.0;
  cfg.catalogue.sigma_per_axis_m = 0.0;
  return cfg;
}

}  // namespace calib::sim
