#include "calib/sim/scenario.hpp"

#include "calib/sim/toml_reader.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

#include "calib/sim/digest.hpp"

namespace calib::sim {

namespace {

using TableReader = TomlTableReader<ScenarioError>;

PoleModel pole_model(TableReader& r, const std::string& key) {
  const std::string s = r.string(key);
  if (s == "itrs_at_epoch") return PoleModel::kItrsAtEpoch;
  if (s == "gcrs_z") return PoleModel::kGcrsZ;
  r.fail(key, "expected \"itrs_at_epoch\" or \"gcrs_z\", got \"" + s + "\"", r.find(key));
}

// One reader per section; each rejects the section's unknown keys.
EarthOrientationParams read_epoch(TableReader t) {
  EarthOrientationParams e;
  e.epoch_jd_utc = t.number("jd_utc");
  e.tai_minus_utc_s = t.number("tai_minus_utc_s");
  e.ut1_minus_utc_s = t.number("ut1_minus_utc_s");
  e.xp_rad = t.number("xp_arcsec") * kRadPerArcsec;
  e.yp_rad = t.number("yp_arcsec") * kRadPerArcsec;
  t.finish();
  return e;
}

OrbitConfig read_orbit(TableReader t) {
  OrbitConfig o;
  o.altitude_m = t.number("altitude_km") * 1e3;
  o.inclination_rad = t.number("inclination_deg") * kRadPerDeg;
  o.raan_rad = t.number("raan_deg") * kRadPerDeg;
  o.arg_latitude_rad = t.number("arg_latitude_deg") * kRadPerDeg;
  o.step_s = t.number("integration_step_s");
  o.pole = pole_model(t, "j2_pole");
  t.finish();
  return o;
}

AreaConfig read_area(TableReader& t) {
  AreaConfig a;
  a.name = t.string("name");
  a.cross_track_m = t.number("cross_track_km") * 1e3;
  a.revolution = t.small_int("revolution");
  a.arg_latitude_rad = t.number("arg_latitude_deg") * kRadPerDeg;
  a.pass_time_s = t.optional_number("pass_time_s");
  t.finish();
  return a;
}

MarkerConfig read_markers(TableReader t) {
  MarkerConfig m;
  m.grid_size = t.small_int("grid_size");
  m.grid_side_m = t.number("grid_side_km") * 1e3;
  const toml::node* rep = t.find("reported");
  if (rep != nullptr && rep->is_string()) {
    if (rep->as_string()->get() != "all") t.fail("reported", "expected an array of integers or \"all\"", rep);
    m.reported.clear();
    for (int k = 1; k <= m.grid_size * m.grid_size; ++k) m.reported.push_back(k);
  } else {
    m.reported = t.int_list("reported");
  }
  m.for_calibration = t.int_list("for_calibration");
  t.finish();
  return m;
}

ImagingConfig read_imaging(TableReader t) {
  ImagingConfig i;
  i.images_per_pass = t.small_int("images_per_pass");
  i.interval_s = t.number("interval_s");
  i.gap_after_image = t.small_int("gap_after_image");
  i.extra_gap_s = t.number("extra_gap_s");
  i.yaw_rad = t.number("yaw_deg") * kRadPerDeg;
  i.pointing_sigma_m = t.number("pointing_sigma_m");
  i.exposure_grid_s = t.number("exposure_grid_s");
  t.finish();
  return i;
}

CameraConfig read_camera(TableReader t) {
  CameraConfig c;
  c.focal_length_m = t.number("focal_length_m");
  c.half_width_x_m = t.number("half_width_x_m");
  c.half_width_y_m = t.number("half_width_y_m");
  c.focal_length_rel_sigma = t.number("focal_length_sigma_percent") / 100.0;
  c.reading_error_halfwidth_m = t.number("reading_error_halfwidth_m");
  c.C_EK_model_rotation = t.vec3("c_ek_model_rotation_arcsec") * kRadPerArcsec;
  t.finish();
  return c;
}

// [misalignment.motion]: every key optional, absent = zero (docs/tracking.md).
MotionConfig read_motion(TableReader t) {
  MotionConfig m;
  const auto vec = [&](const char* key, double scale, Vec3& field) {
    if (t.find(key) != nullptr) field = t.vec3(key) * scale;
  };
  vec("rate_arcsec_per_day", kRadPerArcsec / 86400.0, m.rate_rad_per_s);
  if (const std::optional<double> p = t.optional_number("period_s")) m.period_s = *p;
  vec("harmonic1_amplitude_arcsec", kRadPerArcsec, m.amplitude1_rad);
  vec("harmonic1_phase_deg", kRadPerDeg, m.phase1_rad);
  vec("harmonic2_amplitude_arcsec", kRadPerArcsec, m.amplitude2_rad);
  vec("harmonic2_phase_deg", kRadPerDeg, m.phase2_rad);
  Vec3 rw = Vec3::Zero();  // arcsec after one hour: variance rw^2 per 3600 s
  vec("random_walk_arcsec_per_sqrt_hour", kRadPerArcsec, rw);
  for (int i = 0; i < 3; ++i) {
    if (rw(i) < 0.0) t.fail("random_walk_arcsec_per_sqrt_hour", "expected values >= 0", t.find("random_walk_arcsec_per_sqrt_hour"));
  }
  m.random_walk_rad2_per_s = rw.cwiseAbs2() / 3600.0;
  if (const std::optional<double> h = t.optional_number("random_walk_step_s")) m.random_walk_step_s = *h;
  t.finish();
  return m;
}

MisalignmentConfig read_misalignment(TableReader t) {
  MisalignmentConfig m;
  m.sigma_theta_rad = t.number("sigma_theta_arcmin") * kRadPerArcmin;
  if (t.find("motion") != nullptr) m.motion = read_motion(t.table("motion"));
  t.finish();
  return m;
}

// [campaign]: the [[area]] list repeated on successive revolutions (config.hpp).
CampaignConfig read_campaign(TableReader t) {
  CampaignConfig c;
  c.revolutions = t.small_int("revolutions");
  if (c.revolutions < 1 || c.revolutions > 200) t.fail("revolutions", "expected 1..200", t.find("revolutions"));
  t.finish();
  return c;
}

std::vector<AreaConfig> expand_campaign(const std::vector<AreaConfig>& areas, const CampaignConfig& c,
                                        TableReader& top) {
  if (c.revolutions == 0) return areas;
  std::vector<AreaConfig> out;
  for (int i = 0; i < c.revolutions; ++i) {
    for (const AreaConfig& a : areas) {
      if (a.pass_time_s) top.fail("campaign", "an [[area]] with pass_time_s cannot be repeated", top.find("campaign"));
      AreaConfig r = a;
      r.revolution = a.revolution + i;
      if (i > 0) r.name = a.name + "." + std::to_string(i);  // the first keeps its name (referencing.area)
      out.push_back(r);
    }
  }
  return out;
}

StarTrackerConfig read_star_tracker(TableReader t) {
  StarTrackerConfig s;
  s.count = t.small_int("count");
  s.rate_hz = t.number("rate_hz");
  s.sigma_rad = t.vec3("sigma_arcsec") * kRadPerArcsec;
  s.margin_s = t.number("margin_s");
  t.finish();
  return s;
}

GpsConfig read_gps(TableReader t) {
  GpsConfig g;
  g.rate_hz = t.number("rate_hz");
  g.position_sigma_m = t.number("position_sigma_m");
  g.velocity_sigma_m_per_s = t.number("velocity_sigma_m_per_s");
  g.margin_s = t.number("margin_s");
  t.finish();
  return g;
}

CatalogueConfig read_catalogue(TableReader t) {
  CatalogueConfig c;
  c.enabled = t.boolean("enabled");
  c.markers = t.int_list("markers");
  c.sigma_per_axis_m = t.number("sigma_3d_rms_m") / std::sqrt(3.0);
  t.finish();
  return c;
}

ReferencingConfig read_referencing(TableReader t) {
  ReferencingConfig r;
  r.area = t.string("area");
  r.object = t.small_int("object");
  t.finish();
  return r;
}

// Every key optional: a campaign names only the faults it injects.
FaultConfig read_faults(TableReader t) {
  FaultConfig f;
  const auto key = [&](const char* name, double& field) {
    if (const std::optional<double> x = t.optional_number(name)) field = *x;
  };
  key("centroid_outlier_fraction", f.centroid_outlier_fraction);
  key("centroid_outlier_sigma", f.centroid_outlier_sigma);
  key("misidentified_fraction", f.misidentified_fraction);
  key("tracker_dropout_fraction", f.tracker_dropout_fraction);
  key("tracker_dropout_s", f.tracker_dropout_s);
  key("tracker_stuck_fraction", f.tracker_stuck_fraction);
  key("tracker_stuck_s", f.tracker_stuck_s);
  key("gps_outage_fraction", f.gps_outage_fraction);
  key("gps_outage_s", f.gps_outage_s);
  key("gps_jump_fraction", f.gps_jump_fraction);
  key("gps_jump_m", f.gps_jump_m);
  key("duplicate_fraction", f.duplicate_fraction);
  key("reorder_fraction", f.reorder_fraction);
  key("late_fraction", f.late_fraction);
  key("late_by_s", f.late_by_s);
  key("timestamp_jitter_s", f.timestamp_jitter_s);
  key("nan_fraction", f.nan_fraction);
  key("start_s", f.start_s);
  t.finish();
  return f;
}

ScenarioConfig read(const toml::table& root, const std::string& file) {
  ScenarioConfig c;
  TableReader top(root, TomlMessages{file, "sim/README.md", false}, "");
  c.name = top.string("name");
  const std::int64_t seed = top.integer("seed");
  if (seed < 0) top.fail("seed", "expected an integer >= 0", top.find("seed"));
  c.seed = static_cast<std::uint64_t>(seed);
  c.runs = top.small_int("runs");
  c.eop = read_epoch(top.table("epoch"));
  c.orbit = read_orbit(top.table("orbit"));
  c.areas.clear();
  for (TableReader& t : top.array_of_tables("area")) c.areas.push_back(read_area(t));
  c.markers = read_markers(top.table("markers"));
  c.imaging = read_imaging(top.table("imaging"));
  c.camera = read_camera(top.table("camera"));
  c.misalignment = read_misalignment(top.table("misalignment"));
  c.star_tracker = read_star_tracker(top.table("star_tracker"));
  c.gps = read_gps(top.table("gps"));
  c.catalogue = read_catalogue(top.table("catalogue"));
  c.referencing = read_referencing(top.table("referencing"));
  if (top.find("faults") != nullptr) c.faults = read_faults(top.table("faults"));
  if (top.find("campaign") != nullptr) c.campaign = read_campaign(top.table("campaign"));
  c.areas = expand_campaign(c.areas, c.campaign, top);
  top.finish();
  return c;
}

// validate() names the key; find its line in the document if it has one.
[[noreturn]] void rethrow_invalid(const std::invalid_argument& e, const toml::table& root,
                                  const std::string& file) {
  const std::string msg = e.what();
  const std::string key = msg.substr(0, msg.find(':'));
  std::ostringstream s;
  s << file;
  const toml::node_view<const toml::node> n = toml::at_path(root, key);
  if (n && n.node()->source().begin.line > 0) s << ':' << n.node()->source().begin.line;
  s << ": " << msg;
  throw ScenarioError(s.str());
}

}  // namespace

ScenarioConfig parse_scenario(std::string_view toml_text, const std::string& source_name) {
  toml::table root;
  try {
    root = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << source_name << ':' << e.source().begin.line << ": TOML syntax error: " << e.description();
    throw ScenarioError(s.str());
  }
  ScenarioConfig c = read(root, source_name);
  try {
    c.validate();
    c.faults.validate();
  } catch (const std::invalid_argument& e) {
    rethrow_invalid(e, root, source_name);
  }
  return c;
}

ScenarioConfig load_scenario(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path + ": cannot open scenario file");
  std::ostringstream text;
  text << in.rdbuf();
  const std::string bytes = text.str();
  ScenarioConfig c = parse_scenario(bytes, path);
  c.source = ScenarioSource{path, sha256_hex(bytes)};
  return c;
}

}  // namespace calib::sim
