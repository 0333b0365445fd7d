#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "calib/sim/scenario.hpp"
#include "calib/sim/simulator.hpp"
#include "scenario_text.hpp"

using namespace calib;
using namespace calib::sim;

namespace {

using test::contains;
using test::error_of;
using test::read_text;
const std::string& kDir = test::kScenarioDir;

// Table 3's file with one line replaced (or removed when `with` is empty).
std::string edited(const std::string& line_start, const std::string& with) {
  std::istringstream in(read_text(kDir + "/table3.toml"));
  std::ostringstream out;
  std::string line;
  bool found = false;
  while (std::getline(in, line)) {
    if (!found && line.rfind(line_start, 0) == 0) {
      found = true;
      if (!with.empty()) out << with << '\n';
    } else {
      out << line << '\n';
    }
  }
  EXPECT_TRUE(found) << line_start;
  return out.str();
}


int line_of(const std::string& text, const std::string& line_start) {
  std::istringstream in(text);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.rfind(line_start, 0) == 0) return n;
  }
  return -1;
}


}  // namespace

TEST(Scenario, ShippedFilesLoad) {
  const ScenarioConfig t3 = load_scenario(kDir + "/table3.toml");
  const ScenarioConfig t5 = load_scenario(kDir + "/table5.toml");
  const ScenarioConfig t1 = load_scenario(kDir + "/table1.toml");
  EXPECT_EQ(t3.name, "table3");
  EXPECT_EQ(t3.runs, 100);
  EXPECT_EQ(t3.star_tracker.count, 1);
  EXPECT_DOUBLE_EQ(t3.misalignment.sigma_theta_rad, 10.0 * kRadPerArcmin);
  EXPECT_DOUBLE_EQ(t5.misalignment.sigma_theta_rad, 60.0 * kRadPerArcmin);
  EXPECT_EQ(t3.imaging.yaw_rad, 0.0);
  EXPECT_DOUBLE_EQ(t1.imaging.yaw_rad, 12.0 * kRadPerDeg);
  EXPECT_EQ(t3.imaging.pointing_sigma_m, 10.0);
  EXPECT_EQ(t1.imaging.pointing_sigma_m, 1200.0);
  EXPECT_TRUE(t3.catalogue.enabled);
  EXPECT_FALSE(t1.catalogue.enabled);
  EXPECT_NEAR(t3.catalogue.sigma_per_axis_m, 1.0 / std::sqrt(3.0), 1e-15);
  EXPECT_EQ(t3.markers.reported.size(), 16u);
  EXPECT_EQ(t3.markers.for_calibration, (std::vector<int>{1, 16}));
  ASSERT_EQ(t3.areas.size(), 3u);
  EXPECT_EQ(t3.areas[2].cross_track_m, 300e3);
  EXPECT_DOUBLE_EQ(t3.star_tracker.sigma_rad(2), 12.0 * kRadPerArcsec);
  EXPECT_DOUBLE_EQ(t3.camera.focal_length_rel_sigma, 0.0025);
  EXPECT_EQ(t3.referencing.area, "B");

  // The code defaults are Table 3's file apart from the name and seed.
  const ScenarioConfig d;
  EXPECT_EQ(d.orbit.altitude_m, t3.orbit.altitude_m);
  EXPECT_DOUBLE_EQ(d.orbit.raan_rad, t3.orbit.raan_rad);
  EXPECT_EQ(d.markers.reported, t3.markers.reported);
  EXPECT_EQ(d.camera.half_width_x_m, t3.camera.half_width_x_m);
}

TEST(Scenario, TrackerCountCanBeOverriddenFromCode) {
  ScenarioConfig c = load_scenario(kDir + "/table1.toml");
  c.star_tracker.count = 3;
  const Simulator sim(c);
  const VariantData v = sim.run_variant(0);
  EXPECT_EQ(v.n_trackers, 3);
  EXPECT_TRUE(v.catalogue.empty());
  EXPECT_EQ(v.star_tracker.size(), 3u * sim.passes().size() * sim.passes()[0].tracker.size());
}

TEST(Scenario, MissingKeyIsNamed) {
  const std::string e = error_of(edited("altitude_km", ""));
  EXPECT_TRUE(contains(e, "bad.toml")) << e;
  EXPECT_TRUE(contains(e, "orbit.altitude_km")) << e;
  EXPECT_TRUE(contains(e, "missing")) << e;
}

TEST(Scenario, WrongTypeIsNamedWithItsLine) {
  const std::string e = error_of(edited("interval_s", "interval_s = \"seven\""));
  EXPECT_TRUE(contains(e, "imaging.interval_s")) << e;
  EXPECT_TRUE(contains(e, "expected a number, got a string")) << e;
  EXPECT_TRUE(contains(e, "bad.toml:")) << e;
}

TEST(Scenario, OutOfRangeValueIsNamedWithItsLine) {
  const std::string e = error_of(edited("interval_s", "interval_s = -7.0"));
  EXPECT_TRUE(contains(e, "imaging.interval_s")) << e;
  EXPECT_TRUE(contains(e, "0 < value <= 600 s")) << e;
  EXPECT_TRUE(contains(e, "bad.toml:" + std::to_string(line_of(edited("interval_s", "interval_s = -7.0"), "interval_s")) + ":")) << e;
  const std::string e2 = error_of(edited("sigma_arcsec", "sigma_arcsec = [5.0, 5.0]"));
  EXPECT_TRUE(contains(e2, "star_tracker.sigma_arcsec")) << e2;
  EXPECT_TRUE(contains(e2, "3 numbers")) << e2;
  const std::string e3 = error_of(edited("area = \"B\"", "area = \"D\""));
  EXPECT_TRUE(contains(e3, "referencing.area")) << e3;
  const std::string e4 = error_of(edited("for_calibration", "for_calibration = [1, 17]"));
  EXPECT_TRUE(contains(e4, "markers.for_calibration")) << e4;
}

// Every rate, count and step has an upper limit, checked at load: values that
// used to end in std::bad_alloc, or in a table of zeros, are named with their line.
TEST(Scenario, RatesCountsAndStepsHaveUpperLimits) {
  struct Case {
    const char* line_start;
    const char* with;
    const char* key;
  };
  const Case cases[] = {
      {"rate_hz = 4.0", "rate_hz = 1e9", "star_tracker.rate_hz"},
      {"rate_hz = 2.0", "rate_hz = 1e9", "gps.rate_hz"},
      {"integration_step_s", "integration_step_s = 1e-9", "orbit.integration_step_s"},
      {"interval_s", "interval_s = 1e9", "imaging.interval_s"},
      {"runs", "runs = 1000000000", "runs"},
      {"runs", "runs = 0", "runs"},
      {"runs", "runs = 1", "runs"},
      {"markers = [1, 16]", "markers = []", "catalogue.markers"},
  };
  for (const Case& c : cases) {
    const std::string text = edited(c.line_start, c.with);
    const std::string e = error_of(text);
    EXPECT_TRUE(contains(e, std::string("bad.toml:") + std::to_string(line_of(text, c.with)) + ": " + c.key + ":"))
        << c.with << " -> " << e;
  }
}

// 100 Hz x 16 trackers is within each limit, but not within the samples a pass may hold.
TEST(Scenario, SamplesPerPassAreBounded) {
  std::string text = edited("rate_hz = 4.0", "rate_hz = 100.0");
  text = std::regex_replace(text, std::regex("\ncount = 1"), "\ncount = 16");
  text = std::regex_replace(text, std::regex("\ninterval_s = 7.0"), "\ninterval_s = 600.0");
  const std::string e = error_of(text);
  EXPECT_TRUE(contains(e, "star_tracker.rate_hz: expected at most 2e+06 samples per pass")) << e;
}

TEST(Scenario, BadAreaIsNamedByIndex) {
  const std::string e = error_of(edited("cross_track_km = 300.0", "cross_track_km = \"far\""));
  EXPECT_TRUE(contains(e, "area[2].cross_track_km")) << e;
}

TEST(Scenario, UnknownKeyIsRejected) {
  const std::string e = error_of(edited("altitude_km", "altitude_km = 670.0\naltitud_km = 600.0"));
  EXPECT_TRUE(contains(e, "orbit.altitud_km")) << e;
  EXPECT_TRUE(contains(e, "unknown key")) << e;
}

TEST(Scenario, SyntaxErrorAndMissingFile) {
  const std::string e = error_of("name = \"x\"\nseed = = 3\n");
  EXPECT_TRUE(contains(e, "bad.toml:2")) << e;
  EXPECT_TRUE(contains(e, "syntax")) << e;
  EXPECT_THROW(load_scenario("/nonexistent/x.toml"), ScenarioError);
}
