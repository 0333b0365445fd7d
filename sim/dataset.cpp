#include "calib/sim/dataset.hpp"

#include <erfa.h>

#include <algorithm>
#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "calib/core/rotations.hpp"
#include "calib/sim/earth.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"
#include "calib/sim/toml_reader.hpp"

namespace calib::sim {

namespace fs = std::filesystem;

namespace {

using ManifestReader = TomlTableReader<DataSetError>;
constexpr const char* kFormatName = "calib-dataset";
constexpr const char* kDocReference = "docs/data-format.md";

// ---------------------------------------------------------------- CSV reading

struct Where {
  const std::string* file;
  std::size_t line;
  std::size_t column;
};

[[noreturn]] void fail(const Where& w, const std::string& what) {
  throw DataSetError(*w.file + ":" + std::to_string(w.line) + ":" + std::to_string(w.column) + ": " + what);
}

std::string trimmed(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

struct Field {
  std::string text;  // trimmed
  std::size_t column{1};
};

std::vector<Field> split_fields(const std::string& line) {
  std::vector<Field> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    const std::string raw = line.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const std::size_t lead = raw.find_first_not_of(" \t");
    out.push_back(Field{trimmed(raw), start + 1 + (lead == std::string::npos ? 0 : lead)});
    if (comma == std::string::npos) return out;
    start = comma + 1;
  }
}

// One CSV file: the header chooses one of the layouts the format allows for
// it (the same column names in any order), then rows are read one by one.
class CsvReader {
 public:
  using Layout = std::vector<std::string>;

  CsvReader(const std::string& path, const std::vector<Layout>& layouts) : path_(path), in_(path) {
    if (!in_) throw DataSetError(path_ + ": cannot open");
    if (!next_line()) fail(here(1), "empty file: expected a header line");
    header_ = split_fields(line_);
    choose_layout(layouts);
  }

  [[nodiscard]] std::size_t layout() const { return layout_; }

  // The next data row; false at the end of the file.
  bool next() {
    if (!next_line()) return false;
    if (trimmed(line_).empty()) fail(here(1), "empty line (every line is the header, a comment '#', or a row)");
    fields_ = split_fields(line_);
    if (fields_.size() != header_.size()) {
      fail(here(fields_.size() > header_.size() ? fields_[header_.size()].column : line_.size() + 1),
           std::to_string(fields_.size()) + " fields, the header has " + std::to_string(header_.size()));
    }
    return true;
  }

  [[nodiscard]] std::size_t line() const { return line_no_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] Where at(const std::string& column) const { return here(field(column).column); }

  double number(const std::string& column) const {
    const Field& f = field(column);
    if (f.text.empty()) fail(here(f.column), column + ": empty field, expected a number");
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(f.text.c_str(), &end);
    if (end != f.text.c_str() + f.text.size()) fail(here(f.column), column + ": not a number: '" + f.text + "'");
    if (!std::isfinite(v)) fail(here(f.column), column + ": not a finite number: '" + f.text + "'");
    return v;
  }

  std::uint32_t unsigned_id(const std::string& column, std::uint64_t max = 0xffffffffULL) const {
    const Field& f = field(column);
    const bool digits = !f.text.empty() && f.text.size() <= 10 &&
                        std::all_of(f.text.begin(), f.text.end(), [](char c) { return c >= '0' && c <= '9'; });
    const std::uint64_t v = digits ? std::stoull(f.text) : 0;
    if (!digits || v > max) {
      fail(here(f.column), column + ": expected an integer 0.." + std::to_string(max) + ", got '" + f.text + "'");
    }
    return static_cast<std::uint32_t>(v);
  }

 private:
  [[nodiscard]] Where here(std::size_t column) const { return Where{&path_, line_no_, column}; }

  bool next_line() {
    while (std::getline(in_, line_)) {
      ++line_no_;
      if (!line_.empty() && line_.back() == '\r') line_.pop_back();
      if (!line_.empty() && line_[0] == '#') continue;
      return true;
    }
    return false;
  }

  const Field& field(const std::string& column) const { return fields_[index_.at(column)]; }

  void choose_layout(const std::vector<Layout>& layouts) {
    std::map<std::string, std::size_t> names;
    for (std::size_t i = 0; i < header_.size(); ++i) {
      if (!names.emplace(header_[i].text, i).second) fail(here(header_[i].column), "column '" + header_[i].text + "' twice");
    }
    // The layout sharing the most names is the one meant; name what differs.
    std::size_t best = 0, best_shared = 0;
    for (std::size_t k = 0; k < layouts.size(); ++k) {
      std::size_t shared = 0;
      for (const auto& c : layouts[k]) shared += names.count(c);
      if (shared > best_shared) best = k, best_shared = shared;
    }
    const Layout& want = layouts[best];
    std::string expected;
    for (const auto& c : want) expected += (expected.empty() ? "" : ",") + c;
    for (const Field& h : header_) {
      if (std::find(want.begin(), want.end(), h.text) == want.end()) {
        fail(here(h.column), "unknown column '" + h.text + "' (expected the columns " + expected + ", see " +
                                 kDocReference + ")");
      }
    }
    for (const auto& c : want) {
      if (names.count(c) == 0) fail(here(line_.size() + 1), "missing column '" + c + "' (expected " + expected + ")");
    }
    layout_ = best;
    for (const auto& c : want) index_[c] = names.at(c);
  }

  std::string path_;
  std::ifstream in_;
  std::string line_;
  std::size_t line_no_{0};
  std::vector<Field> header_;
  std::vector<Field> fields_;
  std::map<std::string, std::size_t> index_;
  std::size_t layout_{0};
};

// ---------------------------------------------------------------- writing

// The shortest text that strtod reads back to the same double (std::to_chars).
std::string exact(double x) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

// The same as a TOML float (TOML reads "1" as an integer and "-0" as 0).
std::string toml_float(double x) {
  std::string s = exact(x);
  if (s.find_first_of(".eEni") == std::string::npos) s += ".0";
  return s;
}

std::string toml_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out + "\"";
}

std::string toml_vec3(const Vec3& v) {
  return "[" + toml_float(v(0)) + ", " + toml_float(v(1)) + ", " + toml_float(v(2)) + "]";
}

std::string toml_mat3(const Mat3& m) {
  std::string s = "[";
  for (int i = 0; i < 3; ++i) s += (i ? ", " : "") + toml_vec3(m.row(i).transpose());
  return s + "]";
}

std::string toml_ids(const std::vector<std::uint32_t>& ids) {
  std::string s = "[";
  for (std::size_t i = 0; i < ids.size(); ++i) s += (i ? ", " : "") + std::to_string(ids[i]);
  return s + "]";
}

std::ofstream open_out(const fs::path& p) {
  std::ofstream out(p);
  if (!out) throw DataSetError(p.string() + ": cannot write");
  return out;
}

// ---------------------------------------------------------------- the files

const std::vector<CsvReader::Layout> kStarTrackerLayouts{
    {"t_s", "tracker_id", "q_gcrs_e_w", "q_gcrs_e_x", "q_gcrs_e_y", "q_gcrs_e_z"}};
const std::vector<CsvReader::Layout> kGpsLayouts{
    {"t_s", "r_itrs_x_m", "r_itrs_y_m", "r_itrs_z_m", "v_itrs_x_m_s", "v_itrs_y_m_s", "v_itrs_z_m_s"}};
const std::vector<CsvReader::Layout> kCentroidLayouts{{"t_s", "image_id", "marker_id", "x_m", "y_m"},
                                                      {"t_s", "image_id", "marker_id", "x_px", "y_px"}};
const std::vector<CsvReader::Layout> kCatalogueLayouts{
    {"marker_id", "r_itrs_x_m", "r_itrs_y_m", "r_itrs_z_m", "sigma_m"},
    {"marker_id", "lat_deg", "lon_deg", "h_m", "sigma_m"}};

const std::vector<CsvReader::Layout> kTruthThetaLayouts{
    {"t_s", "image_id", "theta_x_rad", "theta_y_rad", "theta_z_rad"}};

std::string header_of(const CsvReader::Layout& l) {
  std::string s;
  for (const auto& c : l) s += (s.empty() ? "" : ",") + c;
  return s + "\n";
}

// Time order of a stream: non-decreasing over the file.
void check_time(const CsvReader& r, double t, std::optional<double>& previous) {
  if (previous && t < *previous) {
    fail(r.at("t_s"), "time goes backwards: t_s = " + exact(t) + " after " + exact(*previous));
  }
  previous = t;
}

std::vector<StarTrackerSample> read_star_tracker(const std::string& path, int n_trackers) {
  CsvReader r(path, kStarTrackerLayouts);
  std::vector<StarTrackerSample> out;
  std::optional<double> previous;
  std::vector<std::optional<std::pair<double, std::size_t>>> last(static_cast<std::size_t>(n_trackers));
  while (r.next()) {
    StarTrackerSample s;
    s.t_s = r.number("t_s");
    const std::uint32_t id = r.unsigned_id("tracker_id", 255);
    if (id >= static_cast<std::uint32_t>(n_trackers)) {
      fail(r.at("tracker_id"), "tracker_id " + std::to_string(id) + ": the manifest has star_tracker.count = " +
                                   std::to_string(n_trackers) + " (ids 0.." + std::to_string(n_trackers - 1) + ")");
    }
    s.tracker_id = static_cast<std::uint8_t>(id);
    s.q_IE = Quat(r.number("q_gcrs_e_w"), r.number("q_gcrs_e_x"), r.number("q_gcrs_e_y"), r.number("q_gcrs_e_z"));
    const double norm = s.q_IE.coeffs().norm();
    if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
      fail(r.at("q_gcrs_e_w"), "not a unit quaternion: norm " + exact(norm) + " (tolerance " +
                                   exact(kQuaternionNormTolerance) + "; nothing is normalised for you)");
    }
    auto& l = last[id];
    if (l && l->first == s.t_s) {
      fail(r.at("t_s"), "duplicate row: tracker " + std::to_string(id) + " at t_s = " + exact(s.t_s) +
                            " already on line " + std::to_string(l->second));
    }
    check_time(r, s.t_s, previous);
    l = std::make_pair(s.t_s, r.line());
    out.push_back(s);
  }
  return out;
}

std::vector<GpsFix> read_gps(const std::string& path) {
  CsvReader r(path, kGpsLayouts);
  std::vector<GpsFix> out;
  std::optional<double> previous;
  while (r.next()) {
    GpsFix g;
    g.t_s = r.number("t_s");
    g.R_J = Vec3(r.number("r_itrs_x_m"), r.number("r_itrs_y_m"), r.number("r_itrs_z_m"));
    g.V_J = Vec3(r.number("v_itrs_x_m_s"), r.number("v_itrs_y_m_s"), r.number("v_itrs_z_m_s"));
    if (previous && *previous == g.t_s) {
      fail(r.at("t_s"), "duplicate row: a fix at t_s = " + exact(g.t_s) + " already on line " +
                            std::to_string(r.line() - 1));
    }
    check_time(r, g.t_s, previous);
    out.push_back(g);
  }
  return out;
}

struct PixelModel {
  std::optional<double> pitch_m;
  std::optional<Vec2> principal_point_px;
};

std::vector<MarkerCentroid> read_centroids(const std::string& path, const std::set<std::uint32_t>& markers,
                                           const PixelModel& px) {
  CsvReader r(path, kCentroidLayouts);
  const bool pixels = r.layout() == 1;
  std::vector<MarkerCentroid> out;
  std::optional<double> previous;
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> seen;  // (image, marker) -> line
  std::map<std::uint32_t, std::pair<double, std::size_t>> image_time;   // image -> (t, line)
  while (r.next()) {
    MarkerCentroid c;
    c.t_exposure_s = r.number("t_s");
    c.image_id = r.unsigned_id("image_id");
    c.marker_id = r.unsigned_id("marker_id");
    if (markers.count(c.marker_id) == 0) {
      fail(r.at("marker_id"), "unknown marker " + std::to_string(c.marker_id) +
                                  " (not in the manifest's markers.ids)");
    }
    if (pixels) {
      if (!px.pitch_m || !px.principal_point_px) {
        fail(r.at("x_px"), "centroids in pixels need camera.pixel_pitch_m and camera.principal_point_px in the manifest");
      }
      c.x_m = (r.number("x_px") - px.principal_point_px->x()) * *px.pitch_m;
      c.y_m = (r.number("y_px") - px.principal_point_px->y()) * *px.pitch_m;
    } else {
      c.x_m = r.number("x_m");
      c.y_m = r.number("y_m");
    }
    const auto [it, fresh] = seen.emplace(std::make_pair(c.image_id, c.marker_id), r.line());
    if (!fresh) {
      fail(r.at("marker_id"), "duplicate row: image " + std::to_string(c.image_id) + ", marker " +
                                  std::to_string(c.marker_id) + " already on line " + std::to_string(it->second));
    }
    const auto [im, first] = image_time.emplace(c.image_id, std::make_pair(c.t_exposure_s, r.line()));
    if (!first && im->second.first != c.t_exposure_s) {
      fail(r.at("t_s"), "image " + std::to_string(c.image_id) + " has t_s = " + exact(im->second.first) +
                            " on line " + std::to_string(im->second.second) + ": one exposure time per image");
    }
    check_time(r, c.t_exposure_s, previous);
    out.push_back(c);
  }
  return out;
}

std::vector<CatalogueEntry> read_catalogue(const std::string& path, const std::set<std::uint32_t>& markers,
                                           double& sigma_m) {
  CsvReader r(path, kCatalogueLayouts);
  const bool geodetic = r.layout() == 1;
  std::vector<CatalogueEntry> out;
  std::map<std::uint32_t, std::size_t> seen;
  std::optional<std::pair<double, std::size_t>> sigma;
  while (r.next()) {
    CatalogueEntry e;
    e.marker_id = r.unsigned_id("marker_id");
    if (markers.count(e.marker_id) == 0) {
      fail(r.at("marker_id"), "unknown marker " + std::to_string(e.marker_id) + " (not in the manifest's markers.ids)");
    }
    if (const auto [it, fresh] = seen.emplace(e.marker_id, r.line()); !fresh) {
      fail(r.at("marker_id"), "duplicate row: marker " + std::to_string(e.marker_id) + " already on line " +
                                  std::to_string(it->second));
    }
    if (geodetic) {
      const double lat = r.number("lat_deg");
      if (std::abs(lat) > 90.0) fail(r.at("lat_deg"), "lat_deg " + exact(lat) + " outside [-90, 90]");
      e.r_J = ecef_from_geodetic(Geodetic{lat, r.number("lon_deg"), r.number("h_m")});
    } else {
      e.r_J = Vec3(r.number("r_itrs_x_m"), r.number("r_itrs_y_m"), r.number("r_itrs_z_m"));
    }
    const double s = r.number("sigma_m");
    if (s < 0.0) fail(r.at("sigma_m"), "sigma_m " + exact(s) + " is negative");
    if (sigma && sigma->first != s) {
      fail(r.at("sigma_m"), "sigma_m " + exact(s) + " differs from " + exact(sigma->first) + " on line " +
                                std::to_string(sigma->second) +
                                ": format version 1 takes one catalogue sigma for every marker");
    }
    if (!sigma) sigma = std::make_pair(s, r.line());
    out.push_back(e);
  }
  sigma_m = sigma ? sigma->first : 0.0;
  return out;
}

// One row per image, in time order; an image's t_s is its exposure time in
// centroids.csv when it has centroids there.
std::vector<ExposureTheta> read_truth_theta(const std::string& path, const std::vector<MarkerCentroid>& centroids) {
  std::map<std::uint32_t, double> exposure;
  for (const auto& c : centroids) exposure.emplace(c.image_id, c.t_exposure_s);
  CsvReader r(path, kTruthThetaLayouts);
  std::vector<ExposureTheta> out;
  std::map<std::uint32_t, std::size_t> seen;
  std::optional<double> previous;
  while (r.next()) {
    ExposureTheta e;
    e.t_s = r.number("t_s");
    e.image_id = r.unsigned_id("image_id");
    e.theta = Vec3(r.number("theta_x_rad"), r.number("theta_y_rad"), r.number("theta_z_rad"));
    if (const auto [it, fresh] = seen.emplace(e.image_id, r.line()); !fresh) {
      fail(r.at("image_id"), "duplicate row: image " + std::to_string(e.image_id) + " already on line " +
                                 std::to_string(it->second));
    }
    if (const auto it = exposure.find(e.image_id); it != exposure.end() && it->second != e.t_s) {
      fail(r.at("t_s"), "image " + std::to_string(e.image_id) + " has t_s = " + exact(it->second) +
                            " in centroids.csv: the truth is at the exposure");
    }
    check_time(r, e.t_s, previous);
    out.push_back(e);
  }
  return out;
}

bool writes_truth_theta(const DataSet& d) { return d.has_truth && !d.truth_theta.empty(); }

// ---------------------------------------------------------------- manifest

struct Files {
  std::string star_tracker, gps, centroids;
  std::optional<std::string> catalogue, truth, truth_theta;
};

std::optional<std::string> optional_string(ManifestReader& t, const std::string& key) {
  if (t.find(key) == nullptr) return std::nullopt;
  return t.string(key);
}

// A file of the set: a plain name inside the folder.
std::string file_in(ManifestReader& t, const std::string& key, const std::string& name, const fs::path& dir) {
  if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..") {
    t.fail(key, "expected a file name inside the data-set folder, got \"" + name + "\"", t.find(key));
  }
  if (!fs::is_regular_file(dir / name)) t.fail(key, "no file " + (dir / name).string(), t.find(key));
  return (dir / name).string();
}

Files read_files(ManifestReader t, const fs::path& dir, std::int64_t version) {
  Files f;
  f.star_tracker = file_in(t, "star_tracker", t.string("star_tracker"), dir);
  f.gps = file_in(t, "gps", t.string("gps"), dir);
  f.centroids = file_in(t, "centroids", t.string("centroids"), dir);
  if (auto c = optional_string(t, "catalogue")) f.catalogue = file_in(t, "catalogue", *c, dir);
  if (auto c = optional_string(t, "truth")) f.truth = file_in(t, "truth", *c, dir);
  if (auto c = optional_string(t, "truth_theta")) {
    f.truth_theta = file_in(t, "truth_theta", *c, dir);
    if (!f.truth) t.fail("truth_theta", "a moving truth needs the truth it moves from: files.truth", t.find("truth_theta"));
    if (version < 2) t.fail("truth_theta", "truth_theta.csv needs format_version 2", t.find("truth_theta"));
  }
  t.finish();
  return f;
}

EarthOrientationParams read_time(ManifestReader t) {
  EarthOrientationParams e;
  const std::string iso = t.string("epoch_utc");
  try {
    e.epoch_jd_utc = jd_utc_from_iso(iso);
  } catch (const DataSetError& x) {
    t.fail("epoch_utc", x.what(), t.find("epoch_utc"));
  }
  const auto tai = t.optional_number("tai_minus_utc_s");
  e.tai_minus_utc_s = tai ? *tai : tai_minus_utc_at(e.epoch_jd_utc);
  e.ut1_minus_utc_s = t.number("ut1_minus_utc_s");
  e.xp_rad = t.number("xp_rad");
  e.yp_rad = t.number("yp_rad");
  if (std::abs(e.ut1_minus_utc_s) > 1.0) t.fail("ut1_minus_utc_s", "|UT1-UTC| is below 0.9 s by definition", t.find("ut1_minus_utc_s"));
  t.finish();
  return e;
}

PixelModel read_camera(ManifestReader t, DataSet& d) {
  CameraModel& c = d.v.camera_model;
  c.focal_length_m = t.number("focal_length_m");
  c.half_width_x_m = t.number("half_width_x_m");
  c.half_width_y_m = t.number("half_width_y_m");
  if (c.validate() != Status::kOk) t.fail("focal_length_m", "the camera model needs positive sizes", t.find("focal_length_m"));
  PixelModel px;
  px.pitch_m = t.optional_number("pixel_pitch_m");
  if (px.pitch_m && !(*px.pitch_m > 0.0)) t.fail("pixel_pitch_m", "expected a positive pitch", t.find("pixel_pitch_m"));
  if (t.find("principal_point_px") != nullptr) {
    const toml::node* n = t.find("principal_point_px");
    const toml::array* a = n->as_array();
    if (a == nullptr || a->size() != 2 || !(*a)[0].is_number() || !(*a)[1].is_number()) {
      t.fail("principal_point_px", "expected [u0, v0], two numbers", n);
    }
    px.principal_point_px = Vec2((*a)[0].value<double>().value(), (*a)[1].value<double>().value());
  }
  const Mat3 C = t.mat3("C_EK_model");
  if ((C * C.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff() > 1e-9 || C.determinant() < 0.0) {
    t.fail("C_EK_model", "not a rotation matrix (C C^T = I within 1e-9, det +1)", t.find("C_EK_model"));
  }
  d.v.C_EK_model = C;
  d.v.truth.focal_length_model_m = c.focal_length_m;
  t.finish();
  return px;
}

void read_noise(ManifestReader t, SensorNoise& n) {
  n.star_tracker_sigma_rad = t.vec3("star_tracker_sigma_rad");
  n.gps_sigma_m = t.number("gps_sigma_m");
  n.image_sigma_m = t.number("image_sigma_m");
  n.focal_rel_sigma = t.number("focal_rel_sigma");
  for (const char* k : {"gps_sigma_m", "image_sigma_m", "focal_rel_sigma"}) {
    if (t.number(k) < 0.0) t.fail(k, "a sigma is >= 0", t.find(k));
  }
  if ((n.star_tracker_sigma_rad.array() < 0.0).any()) {
    t.fail("star_tracker_sigma_rad", "a sigma is >= 0", t.find("star_tracker_sigma_rad"));
  }
  t.finish();
}

// [onboard] (format version 2): every key optional, the flight default when
// absent. Checked against the limits calib-task puts on its config from the
// wire (kOnboardLimits), so that ground::replay_task runs only what the task
// would take.
OnboardSettings read_onboard(ManifestReader t) {
  OnboardSettings o;
  const OnboardLimits& l = kOnboardLimits;
  const auto in_range = [&](const char* key, Range r, double& out) {
    if (const auto v = t.optional_number(key)) {
      if (!r.contains(*v)) t.fail(key, "expected " + exact(r.lo) + ".." + exact(r.hi) + " (0 = off)", t.find(key));
      out = *v;
    }
  };
  const auto count = [&](const char* key, int hi, int& out) {
    if (t.find(key) == nullptr) return;
    const std::int64_t v = t.integer(key);
    if (v < 0 || v > hi) t.fail(key, "expected 0.." + std::to_string(hi), t.find(key));
    out = static_cast<int>(v);
  };
  in_range("gate_nis", l.gate_nis, o.gate_nis);
  in_range("pair_gate", l.pair_gate, o.pair_gate);
  count("recovery_gated_markers", kMaxGatedMarkers, o.recovery_gated_markers);
  if (const char* key = "theta_random_walk_rad2_per_s"; t.find(key) != nullptr) {
    o.theta_random_walk = t.vec3(key);
    const Range r = l.theta_random_walk_rad2_per_s;
    if (!r.contains(o.theta_random_walk.x()) || !r.contains(o.theta_random_walk.y()) ||
        !r.contains(o.theta_random_walk.z())) {
      t.fail(key, "expected values " + exact(r.lo) + ".." + exact(r.hi) + " (0 = constant theta)", t.find(key));
    }
  }
  count("harmonics", kMaxMotionHarmonics, o.harmonics);
  in_range("harmonic_period_s", l.harmonic_period_s, o.harmonic_period_s);
  in_range("harmonic_sigma_rad", l.harmonic_sigma_rad, o.harmonic_sigma_rad);
  in_range("theta_rate_sigma_rad_per_s", l.theta_rate_sigma_rad_per_s, o.theta_rate_sigma_rad_per_s);
  const MotionModel m{o.harmonic_period_s, 0.0, o.harmonics, o.harmonic_sigma_rad, o.theta_rate_sigma_rad_per_s};
  if (m.on() && !(o.harmonic_period_s >= kMinHarmonicPeriodS)) {
    t.fail("harmonic_period_s",
           "motion states (harmonics with a sigma, or a rate sigma) need a period of at least " +
               exact(kMinHarmonicPeriodS) + " s",
           t.find("harmonic_period_s"));
  }
  t.finish();
  return o;
}

void write_onboard(std::ostream& m, const OnboardSettings& o) {
  m << "[onboard]  # how the onboard filter and the task's checks ran, beyond [noise] (format version 2)\n"
    << "gate_nis = " << toml_float(o.gate_nis) << "\npair_gate = " << toml_float(o.pair_gate)
    << "\nrecovery_gated_markers = " << o.recovery_gated_markers
    << "\ntheta_random_walk_rad2_per_s = " << toml_vec3(o.theta_random_walk) << "\nharmonics = " << o.harmonics
    << "\nharmonic_period_s = " << toml_float(o.harmonic_period_s)
    << "\nharmonic_sigma_rad = " << toml_float(o.harmonic_sigma_rad)
    << "\ntheta_rate_sigma_rad_per_s = " << toml_float(o.theta_rate_sigma_rad_per_s) << "\n\n";
}

std::vector<std::uint32_t> id_list(ManifestReader& t, const std::string& key) {
  std::vector<std::uint32_t> out;
  for (const std::int64_t v : t.integer_list(key)) {
    if (v < 0 || v > 0xffffffffLL) t.fail(key, "ids are 0..4294967295, got " + std::to_string(v), t.find(key));
    out.push_back(static_cast<std::uint32_t>(v));
  }
  return out;
}

void read_markers(ManifestReader t, DataSet& d) {
  d.marker_ids = id_list(t, "ids");
  const std::set<std::uint32_t> ids(d.marker_ids.begin(), d.marker_ids.end());
  if (ids.size() != d.marker_ids.size()) t.fail("ids", "an id appears twice", t.find("ids"));
  if (t.find("for_calibration") != nullptr) {
    d.v.calibration_marker_ids = id_list(t, "for_calibration");
    for (const auto m : d.v.calibration_marker_ids) {
      if (ids.count(m) == 0) t.fail("for_calibration", "marker " + std::to_string(m) + " is not in ids", t.find("for_calibration"));
    }
  } else {
    d.v.calibration_marker_ids = d.marker_ids;
  }
  t.finish();
}

void read_truth(const std::string& path, DataSet& d) {
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw DataSetError(path + ":" + std::to_string(e.source().begin.line) + ":" +
                       std::to_string(e.source().begin.column) + ": TOML syntax error: " +
                       std::string(e.description()));
  }
  ManifestReader t(root, TomlMessages{path, kDocReference, true}, "");
  d.v.truth.theta = t.vec3("theta_rad");
  d.v.truth.C_EK = t.mat3("C_EK");
  d.v.truth.focal_length_m = t.number("focal_length_m");
  t.finish();
  d.has_truth = true;
}

toml::table parse_manifest(const std::string& path) {
  try {
    return toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw DataSetError(path + ":" + std::to_string(e.source().begin.line) + ":" +
                       std::to_string(e.source().begin.column) + ": TOML syntax error: " +
                       std::string(e.description()));
  }
}

// Every CSV of the folder is one the manifest names: a file left out would be
// data silently not read.
void check_no_stray_csv(const fs::path& dir, const Files& f) {
  std::set<std::string> named{f.star_tracker, f.gps, f.centroids};
  if (f.catalogue) named.insert(*f.catalogue);
  if (f.truth_theta) named.insert(*f.truth_theta);
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".csv" && named.count(e.path().string()) == 0) {
      throw DataSetError(e.path().string() + ": a CSV file the manifest does not name ([files]); remove it or name it");
    }
  }
}

}  // namespace

// ---------------------------------------------------------------- time

double jd_utc_from_iso(const std::string& iso) {
  int y = 0, mo = 0, d = 0, h = 0, mi = 0, n = 0;
  double s = 0.0;
  const char* text = iso.c_str();
  if (std::sscanf(text, "%4d-%2d-%2dT%2d:%2d:%lf%n", &y, &mo, &d, &h, &mi, &s, &n) != 6 ||
      !(iso.substr(static_cast<std::size_t>(n)).empty() || iso.substr(static_cast<std::size_t>(n)) == "Z") ||
      iso.size() < 19 || iso[4] != '-' || iso[7] != '-' || iso[10] != 'T' || iso[13] != ':' || iso[16] != ':') {
    throw DataSetError("expected ISO-8601 UTC \"YYYY-MM-DDTHH:MM:SS[.fff][Z]\", got \"" + iso + "\"");
  }
  double d1 = 0.0, d2 = 0.0;
  if (eraDtf2d("UTC", y, mo, d, h, mi, s, &d1, &d2) != 0) {
    throw DataSetError("not a valid UTC date and time: \"" + iso + "\"");
  }
  return d1 + d2;
}

std::string iso_from_jd_utc(double jd_utc) {
  const double d1 = std::floor(jd_utc - 0.5) + 0.5;
  int y = 0, mo = 0, d = 0, hmsf[4] = {0, 0, 0, 0};
  if (eraD2dtf("UTC", 9, d1, jd_utc - d1, &y, &mo, &d, hmsf) != 0) {
    throw DataSetError("epoch JD " + exact(jd_utc) + " cannot be written as a UTC date");
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%09dZ", y, mo, d, hmsf[0], hmsf[1], hmsf[2], hmsf[3]);
  if (jd_utc_from_iso(buf) != jd_utc) {
    throw DataSetError("epoch JD " + exact(jd_utc) + " has no exact ISO-8601 form with nanoseconds (" + buf + ")");
  }
  return buf;
}

double tai_minus_utc_at(double jd_utc) {
  int y = 0, mo = 0, d = 0;
  double fd = 0.0, dat = 0.0;
  if (eraJd2cal(jd_utc, 0.0, &y, &mo, &d, &fd) != 0 || eraDat(y, mo, d, fd, &dat) < 0) {
    throw DataSetError("no TAI-UTC for JD " + exact(jd_utc) + " (before 1960?): give time.tai_minus_utc_s");
  }
  return dat;
}

// ---------------------------------------------------------------- reading

DataSet read_dataset(const std::string& dir_name) {
  const fs::path dir(dir_name);
  const std::string manifest = (dir / "manifest.toml").string();
  if (!fs::is_regular_file(manifest)) throw DataSetError(manifest + ": no manifest (is this a data-set folder?)");
  const toml::table root = parse_manifest(manifest);
  ManifestReader top(root, TomlMessages{manifest, kDocReference, true}, "");
  if (top.string("format") != kFormatName) {
    top.fail("format", std::string("expected \"") + kFormatName + "\"", top.find("format"));
  }
  const std::int64_t version = top.integer("format_version");
  if (version < 1 || version > kDataFormatVersion) {
    top.fail("format_version", "this program reads versions 1 to " + std::to_string(kDataFormatVersion),
             top.find("format_version"));
  }
  DataSet d;
  d.name = top.string("name");
  if (auto s = optional_string(top, "description")) d.description = *s;
  d.v.eop = read_time(top.table("time"));
  const PixelModel px = read_camera(top.table("camera"), d);
  {
    ManifestReader st = top.table("star_tracker");
    const std::int64_t n = st.integer("count");
    if (n < 1 || n > 255) st.fail("count", "expected 1..255 trackers", st.find("count"));
    d.v.n_trackers = static_cast<int>(n);
    st.finish();
  }
  read_noise(top.table("noise"), d.noise);
  if (top.find("onboard") != nullptr) {
    if (version < 2) top.fail("onboard", "an [onboard] table needs format_version 2", top.find("onboard"));
    d.onboard = read_onboard(top.table("onboard"));
  }
  read_markers(top.table("markers"), d);
  const Files f = read_files(top.table("files"), dir, version);
  top.finish();
  check_no_stray_csv(dir, f);

  const std::set<std::uint32_t> ids(d.marker_ids.begin(), d.marker_ids.end());
  d.v.star_tracker = read_star_tracker(f.star_tracker, d.v.n_trackers);
  d.v.gps = read_gps(f.gps);
  d.v.centroids = read_centroids(f.centroids, ids, px);
  if (f.catalogue) d.v.catalogue = read_catalogue(*f.catalogue, ids, d.noise.catalogue_sigma_m);
  if (f.truth) read_truth(*f.truth, d);
  if (f.truth_theta) d.truth_theta = read_truth_theta(*f.truth_theta, d.v.centroids);
  return d;
}

// ---------------------------------------------------------------- writing

int format_version_for(const DataSet& d) { return d.onboard.is_default() && !writes_truth_theta(d) ? 1 : 2; }

void write_dataset(const std::string& dir_name, const DataSet& d) {
  const fs::path dir(dir_name);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw DataSetError(dir_name + ": cannot create: " + ec.message());
  const VariantData& v = d.v;
  const std::string epoch = iso_from_jd_utc(v.eop.epoch_jd_utc);
  {
    std::ofstream m = open_out(dir / "manifest.toml");
    const int version = format_version_for(d);
    m << "# Calibration data set, " << kDocReference << " (format version " << version << ").\n"
      << "format = \"" << kFormatName << "\"\nformat_version = " << version << "\n"
      << "name = " << toml_string(d.name) << "\ndescription = " << toml_string(d.description) << "\n\n"
      << "[time]  # every t_s column: seconds since epoch_utc on the UTC clock\n"
      << "epoch_utc = \"" << epoch << "\"\ntai_minus_utc_s = " << toml_float(v.eop.tai_minus_utc_s) << "\n"
      << "ut1_minus_utc_s = " << toml_float(v.eop.ut1_minus_utc_s) << "\nxp_rad = " << toml_float(v.eop.xp_rad)
      << "\nyp_rad = " << toml_float(v.eop.yp_rad) << "\n\n"
      << "[camera]  # the model camera: f*, detector half-sizes; C*_EK maps camera K to tracker E\n"
      << "focal_length_m = " << toml_float(v.camera_model.focal_length_m) << "\n"
      << "half_width_x_m = " << toml_float(v.camera_model.half_width_x_m) << "\n"
      << "half_width_y_m = " << toml_float(v.camera_model.half_width_y_m) << "\n"
      << "C_EK_model = " << toml_mat3(v.C_EK_model) << "\n\n"
      << "[star_tracker]\ncount = " << v.n_trackers << "\n\n"
      << "[noise]  # the sensor specification, 1 sigma (catalogue: catalogue.csv sigma_m)\n"
      << "star_tracker_sigma_rad = " << toml_vec3(d.noise.star_tracker_sigma_rad) << "\n"
      << "gps_sigma_m = " << toml_float(d.noise.gps_sigma_m) << "\nimage_sigma_m = " << toml_float(d.noise.image_sigma_m)
      << "\nfocal_rel_sigma = " << toml_float(d.noise.focal_rel_sigma) << "\n\n";
    if (!d.onboard.is_default()) write_onboard(m, d.onboard);
    m << "[markers]\nids = " << toml_ids(d.marker_ids) << "\nfor_calibration = " << toml_ids(v.calibration_marker_ids)
      << "\n\n[files]\nstar_tracker = \"star_tracker.csv\"\ngps = \"gps.csv\"\ncentroids = \"centroids.csv\"\n";
    if (!v.catalogue.empty()) m << "catalogue = \"catalogue.csv\"\n";
    if (d.has_truth) m << "truth = \"truth.toml\"\n";
    if (writes_truth_theta(d)) m << "truth_theta = \"truth_theta.csv\"\n";
    if (!m) throw DataSetError((dir / "manifest.toml").string() + ": write failed");
  }
  std::ofstream st = open_out(dir / "star_tracker.csv");
  st << "# q_IE: tracker frame E to GCRS, v_GCRS = q v_E q*, Hamilton, scalar first\n" << header_of(kStarTrackerLayouts[0]);
  for (const auto& s : v.star_tracker) {
    st << exact(s.t_s) << ',' << int(s.tracker_id) << ',' << exact(s.q_IE.w()) << ',' << exact(s.q_IE.x()) << ','
       << exact(s.q_IE.y()) << ',' << exact(s.q_IE.z()) << '\n';
  }
  std::ofstream g = open_out(dir / "gps.csv");
  g << "# spacecraft position and velocity in ITRS (Earth-fixed), m and m/s\n" << header_of(kGpsLayouts[0]);
  for (const auto& x : v.gps) {
    g << exact(x.t_s);
    for (int i = 0; i < 3; ++i) g << ',' << exact(x.R_J(i));
    for (int i = 0; i < 3; ++i) g << ',' << exact(x.V_J(i));
    g << '\n';
  }
  std::ofstream c = open_out(dir / "centroids.csv");
  c << "# focal-plane centroids, m, camera frame K (x = f e_x/e_z), t_s the exposure time\n"
    << header_of(kCentroidLayouts[0]);
  for (const auto& x : v.centroids) {
    c << exact(x.t_exposure_s) << ',' << x.image_id << ',' << x.marker_id << ',' << exact(x.x_m) << ',' << exact(x.y_m)
      << '\n';
  }
  std::error_code rm;
  fs::remove(dir / "catalogue.csv", rm);
  fs::remove(dir / "truth.toml", rm);
  fs::remove(dir / "truth_theta.csv", rm);
  if (!v.catalogue.empty()) {
    std::ofstream k = open_out(dir / "catalogue.csv");
    k << "# known markers in ITRS, m; sigma_m per axis\n" << header_of(kCatalogueLayouts[0]);
    for (const auto& e : v.catalogue) {
      k << e.marker_id << ',' << exact(e.r_J(0)) << ',' << exact(e.r_J(1)) << ',' << exact(e.r_J(2)) << ','
        << exact(d.noise.catalogue_sigma_m) << '\n';
    }
  }
  if (d.has_truth) {
    std::ofstream t = open_out(dir / "truth.toml");
    t << "# The truth this simulated set was made from (for scoring only; no estimator reads it).\n"
      << "theta_rad = " << toml_vec3(v.truth.theta) << "  # C_EK = rot_exp(theta) C*_EK\n"
      << "C_EK = " << toml_mat3(v.truth.C_EK) << "\nfocal_length_m = " << toml_float(v.truth.focal_length_m)
      << "  # the true f\n";
  }
  if (writes_truth_theta(d)) {
    std::ofstream t = open_out(dir / "truth_theta.csv");
    t << "# the true misalignment at each image's exposure, rad: C_EK(t) = rot_exp(theta) C*_EK\n"
      << header_of(kTruthThetaLayouts[0]);
    for (const ExposureTheta& e : d.truth_theta) {
      t << exact(e.t_s) << ',' << e.image_id << ',' << exact(e.theta(0)) << ',' << exact(e.theta(1)) << ','
        << exact(e.theta(2)) << '\n';
    }
    t.flush();
    if (!t) throw DataSetError((dir / "truth_theta.csv").string() + ": write failed");
  }
  for (std::ofstream* f : {&st, &g, &c}) {
    f->flush();
    if (!*f) throw DataSetError(dir_name + ": write failed");
  }
}

DataSet dataset_from_variant(const VariantData& v, const SensorNoise& noise, std::string name,
                             std::string description) {
  DataSet d;
  d.name = std::move(name);
  d.description = std::move(description);
  d.v = v;
  d.noise = noise;
  d.has_truth = true;
  std::set<std::uint32_t> ids;
  for (const auto& m : v.truth.markers) ids.insert(m.marker_id);
  for (const auto& c : v.centroids) ids.insert(c.marker_id);
  for (const auto& e : v.catalogue) ids.insert(e.marker_id);
  d.marker_ids.assign(ids.begin(), ids.end());
  d.truth_theta = moving_truth(v);
  return d;
}

std::vector<ExposureTheta> moving_truth(const VariantData& v) {
  std::vector<ExposureTheta> out;
  if (!v.truth.moving) return out;
  for (const ExposureTruth& e : v.truth.exposures) out.push_back(ExposureTheta{e.t_s, e.image_id, e.theta});
  return out;
}

DataSet simulate_dataset(ScenarioConfig cfg, std::uint64_t seed, std::uint64_t k) {
  cfg.seed = seed;
  const Simulator simulator(cfg);
  const std::string n_st = std::to_string(cfg.star_tracker.count);
  return dataset_from_variant(simulator.run_variant(seed, k), sensor_noise(cfg),
                              cfg.name + "-seed" + std::to_string(seed) + "-variant" + std::to_string(k) + "-nst" + n_st,
                              "simulated: scenario " + cfg.name + ", seed " + std::to_string(seed) + ", variant " +
                                  std::to_string(k) + ", " + n_st + " star tracker(s)");
}

DataSetCounts counts(const DataSet& d) {
  std::set<std::uint32_t> images;
  for (const auto& c : d.v.centroids) images.insert(c.image_id);
  return DataSetCounts{d.v.star_tracker.size(), d.v.gps.size(),        d.v.centroids.size(), d.v.catalogue.size(),
                       images.size(),           d.marker_ids.size(), d.has_truth};
}

std::string summary(const DataSet& d) {
  const DataSetCounts n = counts(d);
  std::ostringstream s;
  s << n.star_tracker << " star-tracker rows (" << d.v.n_trackers << " tracker(s)), " << n.gps << " GPS fixes, "
    << n.centroids << " centroids in " << n.images << " images, " << n.catalogue << " catalogue entries, "
    << n.markers << " marker ids, truth: " << (n.truth ? "yes" : "no")
    << (d.truth_theta.empty() ? "" : " (moving: theta at " + std::to_string(d.truth_theta.size()) + " exposures)")
    << (d.onboard.is_default() ? "" : ", onboard settings: the set's [onboard]");
  return s.str();
}

}  // namespace calib::sim
