// The data-set format (sim/dataset.hpp, docs/data-format.md): write then read
// is the identity bit for bit, the checked-in example is the variant it says
// it is, the unit conversions the reader offers agree with the metric form,
// and every kind of malformed file is refused with "file:line:column: what".
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "calib/sim/dataset.hpp"
#include "calib/sim/earth.hpp"
#include "calib/sim/scenario.hpp"

using namespace calib;
using namespace calib::sim;
namespace fs = std::filesystem;

namespace {

const std::string kExample = std::string(CALIB_EXAMPLE_DATA_DIR) + "/table3";
const std::string kScenarios = CALIB_SIM_SCENARIO_DIR;

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

template <class M>
bool same_bits(const M& a, const M& b) {
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    if (!same_bits(a.data()[i], b.data()[i])) return false;
  }
  return true;
}

// Every field a consumer reads, compared bit for bit.
void expect_same(const DataSet& a, const DataSet& b) {
  ASSERT_EQ(a.v.star_tracker.size(), b.v.star_tracker.size());
  for (std::size_t i = 0; i < a.v.star_tracker.size(); ++i) {
    const auto &x = a.v.star_tracker[i], &y = b.v.star_tracker[i];
    EXPECT_TRUE(same_bits(x.t_s, y.t_s) && same_bits(x.q_IE.coeffs(), y.q_IE.coeffs()) && x.tracker_id == y.tracker_id)
        << "star tracker row " << i;
  }
  ASSERT_EQ(a.v.gps.size(), b.v.gps.size());
  for (std::size_t i = 0; i < a.v.gps.size(); ++i) {
    const auto &x = a.v.gps[i], &y = b.v.gps[i];
    EXPECT_TRUE(same_bits(x.t_s, y.t_s) && same_bits(x.R_J, y.R_J) && same_bits(x.V_J, y.V_J)) << "GPS row " << i;
  }
  ASSERT_EQ(a.v.centroids.size(), b.v.centroids.size());
  for (std::size_t i = 0; i < a.v.centroids.size(); ++i) {
    const auto &x = a.v.centroids[i], &y = b.v.centroids[i];
    EXPECT_TRUE(x.image_id == y.image_id && x.marker_id == y.marker_id && same_bits(x.t_exposure_s, y.t_exposure_s) &&
                same_bits(x.x_m, y.x_m) && same_bits(x.y_m, y.y_m))
        << "centroid row " << i;
  }
  ASSERT_EQ(a.v.catalogue.size(), b.v.catalogue.size());
  for (std::size_t i = 0; i < a.v.catalogue.size(); ++i) {
    EXPECT_EQ(a.v.catalogue[i].marker_id, b.v.catalogue[i].marker_id);
    EXPECT_TRUE(same_bits(a.v.catalogue[i].r_J, b.v.catalogue[i].r_J)) << "catalogue row " << i;
  }
  EXPECT_TRUE(same_bits(a.v.eop.epoch_jd_utc, b.v.eop.epoch_jd_utc));
  EXPECT_TRUE(same_bits(a.v.eop.tai_minus_utc_s, b.v.eop.tai_minus_utc_s));
  EXPECT_TRUE(same_bits(a.v.eop.ut1_minus_utc_s, b.v.eop.ut1_minus_utc_s));
  EXPECT_TRUE(same_bits(a.v.eop.xp_rad, b.v.eop.xp_rad) && same_bits(a.v.eop.yp_rad, b.v.eop.yp_rad));
  EXPECT_TRUE(same_bits(a.v.camera_model.focal_length_m, b.v.camera_model.focal_length_m));
  EXPECT_TRUE(same_bits(a.v.camera_model.half_width_x_m, b.v.camera_model.half_width_x_m));
  EXPECT_TRUE(same_bits(a.v.camera_model.half_width_y_m, b.v.camera_model.half_width_y_m));
  EXPECT_TRUE(same_bits(a.v.C_EK_model, b.v.C_EK_model));
  EXPECT_EQ(a.v.n_trackers, b.v.n_trackers);
  EXPECT_EQ(a.v.calibration_marker_ids, b.v.calibration_marker_ids);
  EXPECT_EQ(a.marker_ids, b.marker_ids);
  EXPECT_TRUE(same_bits(a.noise.star_tracker_sigma_rad, b.noise.star_tracker_sigma_rad));
  EXPECT_TRUE(same_bits(a.noise.gps_sigma_m, b.noise.gps_sigma_m));
  EXPECT_TRUE(same_bits(a.noise.catalogue_sigma_m, b.noise.catalogue_sigma_m));
  EXPECT_TRUE(same_bits(a.noise.image_sigma_m, b.noise.image_sigma_m));
  EXPECT_TRUE(same_bits(a.noise.focal_rel_sigma, b.noise.focal_rel_sigma));
  EXPECT_TRUE(calib::same_bits(a.onboard, b.onboard));
  ASSERT_EQ(a.truth_theta.size(), b.truth_theta.size());
  for (std::size_t i = 0; i < a.truth_theta.size(); ++i) {
    const auto &x = a.truth_theta[i], &y = b.truth_theta[i];
    EXPECT_TRUE(same_bits(x.t_s, y.t_s) && x.image_id == y.image_id && same_bits(x.theta, y.theta)) << "truth row " << i;
  }
  ASSERT_EQ(a.has_truth, b.has_truth);
  if (a.has_truth) {
    EXPECT_TRUE(same_bits(a.v.truth.theta, b.v.truth.theta));
    EXPECT_TRUE(same_bits(a.v.truth.C_EK, b.v.truth.C_EK));
    EXPECT_TRUE(same_bits(a.v.truth.focal_length_m, b.v.truth.focal_length_m));
  }
}

// A scratch copy of the example data set, edited per test.
class Scratch {
 public:
  explicit Scratch(const std::string& tag)
      : dir_(fs::path(::testing::TempDir()) / ("calib_dataset_" + tag + "_" + std::to_string(getpid()))) {
    fs::remove_all(dir_);
    fs::copy(kExample, dir_, fs::copy_options::recursive);
  }
  ~Scratch() { fs::remove_all(dir_); }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;

  [[nodiscard]] std::string dir() const { return dir_.string(); }
  [[nodiscard]] std::string file(const std::string& name) const { return (dir_ / name).string(); }

  // Line `n` (1-based) of `name` replaced by `text`.
  void set_line(const std::string& name, std::size_t n, const std::string& text) const {
    std::vector<std::string> lines = read_lines(name);
    ASSERT_LE(n, lines.size());
    lines[n - 1] = text;
    write_lines(name, lines);
  }
  [[nodiscard]] std::string line(const std::string& name, std::size_t n) const { return read_lines(name).at(n - 1); }
  void append(const std::string& name, const std::string& text) const {
    std::vector<std::string> lines = read_lines(name);
    lines.push_back(text);
    write_lines(name, lines);
  }

 private:
  [[nodiscard]] std::vector<std::string> read_lines(const std::string& name) const {
    std::ifstream in(file(name));
    std::vector<std::string> lines;
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    return lines;
  }
  void write_lines(const std::string& name, const std::vector<std::string>& lines) const {
    std::ofstream out(file(name));
    for (const auto& l : lines) out << l << '\n';
  }
  fs::path dir_;
};

// The message read_dataset throws for the folder (empty if none).
std::string error_of(const std::string& dir) {
  try {
    (void)read_dataset(dir);
  } catch (const DataSetError& e) {
    return e.what();
  }
  return {};
}

// Field `k` (0-based) of a CSV line replaced.
std::string with_field(const std::string& line, std::size_t k, const std::string& value) {
  std::vector<std::string> f;
  std::stringstream s(line);
  for (std::string x; std::getline(s, x, ',');) f.push_back(x);
  f.at(k) = value;
  std::string out;
  for (std::size_t i = 0; i < f.size(); ++i) out += (i ? "," : "") + f[i];
  return out;
}

// 1-based column where field k of the line starts.
std::size_t column_of(const std::string& line, std::size_t k) {
  std::size_t pos = 0;
  for (std::size_t i = 0; i < k; ++i) pos = line.find(',', pos) + 1;
  return pos + 1;
}

}  // namespace

TEST(DataSet, WriteThenReadIsTheIdentity) {
  ScenarioConfig cfg = load_scenario(kScenarios + "/table3.toml");
  cfg.star_tracker.count = 3;
  const DataSet d = simulate_dataset(cfg, 7, 2);
  const std::string dir = (fs::path(::testing::TempDir()) / ("calib_dataset_rt_" + std::to_string(getpid()))).string();
  write_dataset(dir, d);
  const DataSet back = read_dataset(dir);
  expect_same(d, back);
  EXPECT_EQ(back.name, d.name);
  fs::remove_all(dir);
}

// A run's onboard settings (gates, moving-theta tuning, recovery) travel in the
// [onboard] table of format version 2, bit for bit; a set with the flight
// defaults is written as version 1 without it, as before the table existed.
TEST(DataSet, OnboardSettingsTravelInAVersion2Table) {
  DataSet d = simulate_dataset(load_scenario(kScenarios + "/table3.toml"), 1, 0);
  const std::string dir = (fs::path(::testing::TempDir()) / ("calib_dataset_onb_" + std::to_string(getpid()))).string();
  const auto manifest = [&] {
    std::ifstream in(dir + "/manifest.toml");
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  ASSERT_TRUE(d.onboard.is_default());
  EXPECT_EQ(format_version_for(d), 1);
  write_dataset(dir, d);
  EXPECT_NE(manifest().find("format_version = 1\n"), std::string::npos);
  EXPECT_EQ(manifest().find("[onboard]"), std::string::npos);
  EXPECT_TRUE(read_dataset(dir).onboard.is_default());

  // Every field off its default, none of them a short decimal.
  OnboardSettings& o = d.onboard;
  o.gate_nis = 19.0 / 3.0;
  o.pair_gate = 0.0;
  o.recovery_gated_markers = 7;
  o.theta_random_walk = Vec3(1.0 / 3.0, 0.0, 2.0 / 7.0) * 1e-14;
  o.harmonics = 1;
  o.harmonic_period_s = 5880.0 + 1.0 / 3.0;
  o.harmonic_sigma_rad = 2.0 / 3.0 * 1e-5;
  o.theta_rate_sigma_rad_per_s = 1.0 / 7.0 * 1e-9;
  EXPECT_EQ(format_version_for(d), 2);
  write_dataset(dir, d);
  EXPECT_NE(manifest().find("format_version = 2\n"), std::string::npos);
  EXPECT_NE(manifest().find("[onboard]"), std::string::npos);
  const DataSet back = read_dataset(dir);
  expect_same(d, back);
  EXPECT_FALSE(back.onboard.is_default());
  // Each field alone is enough to need the table.
  for (int k = 0; k < 8; ++k) {
    OnboardSettings one{};
    switch (k) {
      case 0: one.gate_nis = 0.0; break;
      case 1: one.theta_random_walk.z() = 1e-16; break;
      case 2: one.harmonics = 2; break;
      case 3: one.harmonic_period_s = 6000.0; break;
      case 4: one.harmonic_sigma_rad = 1e-6; break;
      case 5: one.theta_rate_sigma_rad_per_s = 1e-10; break;
      case 6: one.pair_gate = 30.0; break;
      default: one.recovery_gated_markers = 0; break;
    }
    EXPECT_FALSE(one.is_default()) << k;
  }
  fs::remove_all(dir);
}

// A simulated moving theta travels as theta at each exposure (truth_theta.csv,
// format version 2), bit for bit; a constant one does not write the file.
TEST(DataSet, AMovingTruthTravelsAsThetaAtEachExposure) {
  const DataSet d = simulate_dataset(load_scenario(kScenarios + "/campaign_smoke.toml"), 1, 0);
  ASSERT_TRUE(d.v.truth.moving);
  ASSERT_EQ(d.truth_theta.size(), d.v.truth.exposures.size());
  for (std::size_t i = 0; i < d.truth_theta.size(); ++i) {
    EXPECT_TRUE(same_bits(d.truth_theta[i].theta, d.v.truth.motion.theta(d.truth_theta[i].t_s))) << i;
  }
  EXPECT_EQ(format_version_for(d), 2);
  const std::string dir = (fs::path(::testing::TempDir()) / ("calib_dataset_mv_" + std::to_string(getpid()))).string();
  write_dataset(dir, d);
  const DataSet back = read_dataset(dir);
  expect_same(d, back);
  EXPECT_NE(summary(back).find("truth: yes (moving: theta at " + std::to_string(d.truth_theta.size()) + " exposures)"),
            std::string::npos)
      << summary(back);
  // The same set without the motion: no file, version 1.
  DataSet still = d;
  still.truth_theta.clear();
  write_dataset(dir, still);
  EXPECT_FALSE(fs::exists(fs::path(dir) / "truth_theta.csv"));
  EXPECT_EQ(read_dataset(dir).truth_theta.size(), 0u);
  EXPECT_EQ(format_version_for(still), 1);
  fs::remove_all(dir);
}

TEST(DataSet, TheExampleIsTheVariantItNames) {
  const DataSet example = read_dataset(kExample);
  const DataSet sim = simulate_dataset(load_scenario(kScenarios + "/table3.toml"), 1, 0);
  EXPECT_EQ(example.name, sim.name);
  expect_same(example, sim);
  const DataSetCounts n = counts(example);
  EXPECT_EQ(n.star_tracker, sim.v.star_tracker.size());
  EXPECT_EQ(n.catalogue, sim.v.catalogue.size());
  EXPECT_NE(summary(example).find(std::to_string(n.centroids) + " centroids in " + std::to_string(n.images) + " images"),
            std::string::npos);
}

TEST(DataSet, EpochIsoAndTaiMinusUtcFromErfa) {
  EXPECT_EQ(jd_utc_from_iso("2026-06-21T12:00:00Z"), 2461213.0);
  EXPECT_EQ(jd_utc_from_iso("2026-06-21T12:00:00"), 2461213.0);
  EXPECT_EQ(iso_from_jd_utc(2461213.0), "2026-06-21T12:00:00.000000000Z");
  EXPECT_EQ(tai_minus_utc_at(2461213.0), 37.0);        // since 2017-01-01
  EXPECT_EQ(tai_minus_utc_at(2451545.0), 32.0);        // 2000-01-01
  EXPECT_THROW((void)jd_utc_from_iso("2026-06-21 12:00:00"), DataSetError);
  EXPECT_THROW((void)jd_utc_from_iso("2026-13-01T00:00:00"), DataSetError);
}

TEST(DataSet, TaiMinusUtcDefaultsToErfa) {
  Scratch s("tai");
  s.set_line("manifest.toml", 9, "# tai_minus_utc_s left out");
  EXPECT_EQ(read_dataset(s.dir()).v.eop.tai_minus_utc_s, 37.0);
}

// Pixels with a pitch and principal point, and a geodetic catalogue, read as
// the metric ITRS form they convert to.
TEST(DataSet, PixelCentroidsAndGeodeticCatalogueConvert) {
  const DataSet metric = read_dataset(kExample);
  Scratch s("units");
  const double pitch = 5.5e-6;
  const double u0 = 8192.5, v0 = 8190.0;
  {
    std::ofstream c(s.file("centroids.csv"));
    c << "t_s,image_id,marker_id,x_px,y_px\n";
    c.precision(17);
    for (const auto& x : metric.v.centroids) {
      c << x.t_exposure_s << ',' << x.image_id << ',' << x.marker_id << ',' << x.x_m / pitch + u0 << ','
        << x.y_m / pitch + v0 << '\n';
    }
    std::ofstream k(s.file("catalogue.csv"));
    k << "marker_id,lat_deg,lon_deg,h_m,sigma_m\n";
    k.precision(17);
    for (const auto& e : metric.v.catalogue) {
      const Geodetic g = geodetic_from_ecef(e.r_J);
      k << e.marker_id << ',' << g.lat_deg << ',' << g.lon_deg << ',' << g.h_m << ',' << metric.noise.catalogue_sigma_m
        << '\n';
    }
  }
  // Without a pitch the pixels cannot be read.
  EXPECT_NE(error_of(s.dir()).find("centroids.csv:2:"), std::string::npos) << error_of(s.dir());
  {
    // The camera table gets the pixel model (inserted after its first key).
    std::ifstream in(s.file("manifest.toml"));
    std::stringstream text;
    text << in.rdbuf();
    std::string m = text.str();
    const std::string key = "half_width_y_m";
    m.insert(m.find(key), "pixel_pitch_m = 5.5e-6\nprincipal_point_px = [8192.5, 8190.0]\n");
    std::ofstream(s.file("manifest.toml")) << m;
  }
  const DataSet px = read_dataset(s.dir());
  ASSERT_EQ(px.v.centroids.size(), metric.v.centroids.size());
  for (std::size_t i = 0; i < px.v.centroids.size(); ++i) {
    EXPECT_NEAR(px.v.centroids[i].x_m, metric.v.centroids[i].x_m, 1e-15);
    EXPECT_NEAR(px.v.centroids[i].y_m, metric.v.centroids[i].y_m, 1e-15);
  }
  ASSERT_EQ(px.v.catalogue.size(), metric.v.catalogue.size());
  for (std::size_t i = 0; i < px.v.catalogue.size(); ++i) {
    EXPECT_LT((px.v.catalogue[i].r_J - metric.v.catalogue[i].r_J).norm(), 1e-6);
  }
}

// ---- malformed files: one test per kind, each the message with its position.

TEST(DataSetRefuses, AMissingColumn) {
  Scratch s("missing");
  s.set_line("gps.csv", 2, "t_s,r_itrs_x_m,r_itrs_y_m,r_itrs_z_m,v_itrs_x_m_s,v_itrs_y_m_s");
  const std::string e = error_of(s.dir());
  EXPECT_NE(e.find(s.file("gps.csv") + ":2:"), std::string::npos) << e;
  EXPECT_NE(e.find("missing column 'v_itrs_z_m_s'"), std::string::npos) << e;
}

TEST(DataSetRefuses, AMisnamedColumn) {
  Scratch s("misnamed");
  s.set_line("star_tracker.csv", 2, "t_s,tracker_id,q_w,q_gcrs_e_x,q_gcrs_e_y,q_gcrs_e_z");
  const std::string e = error_of(s.dir());
  EXPECT_NE(e.find(s.file("star_tracker.csv") + ":2:16: unknown column 'q_w'"), std::string::npos) << e;
}

TEST(DataSetRefuses, ANonNumber) {
  Scratch s("nonnumber");
  const std::string row = s.line("gps.csv", 5);
  s.set_line("gps.csv", 5, with_field(row, 2, "12.5m"));
  const std::string e = error_of(s.dir());
  EXPECT_NE(e.find(s.file("gps.csv") + ":5:" + std::to_string(column_of(row, 2)) +
                   ": r_itrs_y_m: not a number: '12.5m'"),
            std::string::npos)
      << e;
}

TEST(DataSetRefuses, NaN) {
  Scratch s("nan");
  const std::string row = s.line("centroids.csv", 7);
  s.set_line("centroids.csv", 7, with_field(row, 3, "nan"));
  const std::string e = error_of(s.dir());
  EXPECT_NE(e.find(s.file("centroids.csv") + ":7:" + std::to_string(column_of(row, 3)) +
                   ": x_m: not a finite number: 'nan'"),
            std::string::npos)
      << e;
}

TEST(DataSetRefuses, ANonUnitQuaternion) {
  Scratch s("quat");
  const std::string row = s.line("star_tracker.csv", 10);
  s.set_line("star_tracker.csv", 10, with_field(row, 2, "0.9"));
  const std::string e = error_of(s.dir());
  EXPECT_NE(e.find(s.file("star_tracker.csv") + ":10:" + std::to_string(column_of(row, 2)) +
                   ": not a unit quaternion: norm"),
            std::string::npos)
      << e;
}

TEST(DataSetRefuses, TimeGoingBackwards) {
  Scratch s("backwards");
  const std::string row = s.line("gps.csv", 20);
  s.set_line("gps.csv", 20, with_field(row, 0, "1.5"));
  const std::string e = error_of(s.dir());
  EXPECT_NE(e.find(s.file("gps.csv") + ":20:1: time goes backwards: t_s = 1.5 after"), std::string::npos) << e;
}

TEST(DataSetRefuses, ADuplicateRow) {
  Scratch s("duplicate");
  s.set_line("star_tracker.csv", 4, s.line("star_tracker.csv", 3));
  const std::string e = error_of(s.dir());
  EXPECT_NE(e.find(s.file("star_tracker.csv") + ":4:1: duplicate row: tracker 0 at t_s = 2238 already on line 3"),
            std::string::npos)
      << e;
  Scratch c("duplicate_centroid");
  c.set_line("centroids.csv", 4, c.line("centroids.csv", 3));
  const std::string ce = error_of(c.dir());
  EXPECT_NE(ce.find(c.file("centroids.csv") + ":4:"), std::string::npos) << ce;
  EXPECT_NE(ce.find("duplicate row: image 101, marker 101 already on line 3"), std::string::npos) << ce;
}

TEST(DataSetRefuses, AnUnknownMarker) {
  Scratch s("unknown");
  const std::string row = s.line("centroids.csv", 3);
  s.set_line("centroids.csv", 3, with_field(row, 2, "999"));
  const std::string e = error_of(s.dir());
  EXPECT_NE(e.find(s.file("centroids.csv") + ":3:" + std::to_string(column_of(row, 2)) +
                   ": unknown marker 999 (not in the manifest's markers.ids)"),
            std::string::npos)
      << e;
}

TEST(DataSetRefuses, ABadManifest) {
  Scratch s("manifest");
  s.set_line("manifest.toml", 3, "format_version = 3");
  EXPECT_NE(error_of(s.dir()).find(s.file("manifest.toml") + ":3:18: format_version: this program reads versions 1 to 2"),
            std::string::npos)
      << error_of(s.dir());
  s.set_line("manifest.toml", 3, "format_version = 0");
  EXPECT_NE(error_of(s.dir()).find(":3:18: format_version: this program reads versions 1 to 2"), std::string::npos)
      << error_of(s.dir());
  Scratch m("manifest_key");
  m.set_line("manifest.toml", 10, "ut1_minus_utc_s = 0.0\nut1_utc_s = 0.1");
  EXPECT_NE(error_of(m.dir()).find(m.file("manifest.toml") + ":11:13: time.ut1_utc_s: unknown key"), std::string::npos)
      << error_of(m.dir());
  Scratch c("stray");
  std::ofstream(c.file("extra.csv")) << "a\n";
  EXPECT_NE(error_of(c.dir()).find("extra.csv: a CSV file the manifest does not name"), std::string::npos);
}

TEST(DataSetRefuses, ABadTruthTheta) {
  // The example (version 1, with truth.toml) given a truth_theta.csv of its first two images.
  const auto error_with = [](const std::string& tag, int version, const std::string& rows, bool truth = true) {
    Scratch s(tag);
    s.set_line("manifest.toml", 3, "format_version = " + std::to_string(version));
    s.set_line("manifest.toml", 38, truth ? "truth = \"truth.toml\"\ntruth_theta = \"truth_theta.csv\""
                                          : "truth_theta = \"truth_theta.csv\"");
    std::ofstream(s.file("truth_theta.csv")) << "t_s,image_id,theta_x_rad,theta_y_rad,theta_z_rad\n" << rows;
    return std::make_pair(error_of(s.dir()), s.file("truth_theta.csv"));
  };
  const std::string good = "2243,101,1e-3,2e-3,3e-3\n2250,102,1e-3,2e-3,3.5e-3\n";
  EXPECT_EQ(error_with("tt_ok", 2, good).first, "");
  EXPECT_NE(error_with("tt_v1", 1, good).first.find("files.truth_theta: truth_theta.csv needs format_version 2"),
            std::string::npos);
  EXPECT_NE(error_with("tt_notruth", 2, good, false).first.find("files.truth_theta: a moving truth needs the truth it "
                                                               "moves from: files.truth"),
            std::string::npos);
  const auto [late, late_file] = error_with("tt_time", 2, "2243,101,0,0,0\n2250.5,102,0,0,0\n");
  EXPECT_NE(late.find(late_file + ":3:1: image 102 has t_s = 2250 in centroids.csv"), std::string::npos) << late;
  const auto [dup, dup_file] = error_with("tt_dup", 2, "2243,101,0,0,0\n2243,101,0,0,0\n");
  EXPECT_NE(dup.find(dup_file + ":3:6: duplicate row: image 101 already on line 2"), std::string::npos) << dup;
  const auto [back, back_file] = error_with("tt_back", 2, "2250,102,0,0,0\n2243,101,0,0,0\n");
  EXPECT_NE(back.find(back_file + ":3:1: time goes backwards"), std::string::npos) << back;
}

TEST(DataSetRefuses, ABadOnboardTable) {
  // The example's manifest ends with [files]; an [onboard] table appended after it.
  const auto error_with = [](const std::string& tag, int version, const std::string& table) {
    Scratch s(tag);
    s.set_line("manifest.toml", 3, "format_version = " + std::to_string(version));
    s.append("manifest.toml", "[onboard]\n" + table);
    return std::make_pair(error_of(s.dir()), s.file("manifest.toml"));
  };
  const auto [v1, v1_file] = error_with("onb_v1", 1, "gate_nis = 10.0");
  EXPECT_NE(v1.find(v1_file + ":"), std::string::npos) << v1;
  EXPECT_NE(v1.find(": onboard: an [onboard] table needs format_version 2"), std::string::npos) << v1;
  // Each a refusal with its message; the ranges are the wire's (calib-task refuses a config outside
  // them), so that a replay in the ground tool runs only what the task would take.
  const struct {
    const char* tag;
    const char* table;
    const char* want;
  } refused[] = {
      {"onb_harm", "harmonics = 3", "onboard.harmonics: expected 0..2"},
      {"onb_neg", "gate_nis = -1.0", "onboard.gate_nis: expected 0..10000 (0 = off)"},
      {"onb_pair", "pair_gate = 2e4", "onboard.pair_gate: expected 0..10000"},
      {"onb_gate", "gate_nis = 1.5e4", "onboard.gate_nis: expected 0..10000"},
      {"onb_hs", "harmonic_sigma_rad = 2e-3", "onboard.harmonic_sigma_rad: expected 0..0.001"},
      {"onb_rs", "theta_rate_sigma_rad_per_s = 1e-7", "onboard.theta_rate_sigma_rad_per_s: expected 0..1e-08"},
      {"onb_hp", "harmonic_period_s = 2e6", "onboard.harmonic_period_s: expected 0..1e+06"},
      {"onb_rwhi", "theta_random_walk_rad2_per_s = [0.0, 0.0, 1e-9]",
       "onboard.theta_random_walk_rad2_per_s: expected values 0..1e-10"},
      {"onb_rec", "recovery_gated_markers = 9", "onboard.recovery_gated_markers: expected 0..8"},
      {"onb_rw", "theta_random_walk_rad2_per_s = [0.0, -1e-15, 0.0]",
       "onboard.theta_random_walk_rad2_per_s: expected values 0..1e-10 (0 = constant theta)"},
  };
  for (const auto& r : refused) {
    const std::string error = error_with(r.tag, 2, r.table).first;
    EXPECT_NE(error.find(r.want), std::string::npos) << r.table << "\n" << error;
  }
  const std::string period = error_with("onb_per", 2, "harmonics = 2\nharmonic_sigma_rad = 1e-5").first;
  EXPECT_NE(period.find("onboard.harmonic_period_s: motion states (harmonics with a sigma, or a rate sigma) need a "
                        "period of at least 600 s"),
            std::string::npos)
      << period;
  // Just under the wire's shortest period: calib-task would refuse it, so the reader does.
  const std::string short_period =
      error_with("onb_per600", 2, "theta_rate_sigma_rad_per_s = 1e-10\nharmonic_period_s = 599.9").first;
  EXPECT_NE(short_period.find("onboard.harmonic_period_s: motion states"), std::string::npos) << short_period;
  EXPECT_NE(error_with("onb_key", 2, "gate = 10.0").first.find("onboard.gate: unknown key"), std::string::npos);

  // The keys are optional: the ones given, the flight defaults for the rest.
  Scratch ok("onb_ok");
  ok.set_line("manifest.toml", 3, "format_version = 2");
  ok.append("manifest.toml", "[onboard]\ntheta_rate_sigma_rad_per_s = 1e-10\nharmonic_period_s = 5900.0");
  const DataSet d = read_dataset(ok.dir());
  OnboardSettings want{};
  want.theta_rate_sigma_rad_per_s = 1e-10;
  want.harmonic_period_s = 5900.0;
  EXPECT_TRUE(calib::same_bits(d.onboard, want));
}
