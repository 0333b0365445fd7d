// Fault injection (sim/faults.hpp) and the [faults] section of a scenario.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include "calib/sim/faults.hpp"
#include "calib/sim/playback.hpp"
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



// Table 3 with a [faults] section of these lines.
std::string with_faults(const std::string& lines) { return read_text(kDir + "/table3.toml") + "\n[faults]\n" + lines + "\n"; }

// Bit for bit, field by field (a struct's padding is not a value).
bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same(const StarTrackerSample& a, const StarTrackerSample& b) {
  return same(a.t_s, b.t_s) && a.tracker_id == b.tracker_id && same(a.q_IE.w(), b.q_IE.w()) &&
         same(a.q_IE.x(), b.q_IE.x()) && same(a.q_IE.y(), b.q_IE.y()) && same(a.q_IE.z(), b.q_IE.z());
}
bool same(const Vec3& a, const Vec3& b) { return same(a(0), b(0)) && same(a(1), b(1)) && same(a(2), b(2)); }
bool same(const GpsFix& a, const GpsFix& b) { return same(a.t_s, b.t_s) && same(a.R_J, b.R_J) && same(a.V_J, b.V_J); }
bool same(const MarkerCentroid& a, const MarkerCentroid& b) {
  return a.image_id == b.image_id && a.marker_id == b.marker_id && same(a.t_exposure_s, b.t_exposure_s) &&
         same(a.x_m, b.x_m) && same(a.y_m, b.y_m);
}
bool same(const CatalogueEntry& a, const CatalogueEntry& b) { return a.marker_id == b.marker_id && same(a.r_J, b.r_J); }

template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!same(a[i], b[i])) return false;
  }
  return true;
}

bool same_outputs(const VariantData& a, const VariantData& b) {
  return same_bytes(a.star_tracker, b.star_tracker) && same_bytes(a.gps, b.gps) && same_bytes(a.centroids, b.centroids) &&
         same_bytes(a.catalogue, b.catalogue);
}

struct Fixture {
  ScenarioConfig cfg = load_scenario(kDir + "/table3.toml");
  Simulator sim{cfg};
  VariantData clean = sim.run_variant(3);

  // The clean variant with only `f` injected.
  std::pair<VariantData, FaultLog> faulted(const FaultConfig& f) const {
    ScenarioConfig c = cfg;
    c.faults = f;
    VariantData v = clean;
    FaultLog log = apply_faults(c, v);
    return {std::move(v), std::move(log)};
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

template <class S>
std::vector<S> sorted_by_time(std::vector<S> v) {
  std::stable_sort(v.begin(), v.end(),
                   [](const S& a, const S& b) { return InputTraits<S>::time_of(a) < InputTraits<S>::time_of(b); });
  return v;
}

}  // namespace

TEST(FaultsScenario, AbsentSectionIsAllOffAndTheExampleLoads) {
  const ScenarioConfig t3 = load_scenario(kDir + "/table3.toml");
  EXPECT_FALSE(t3.faults.any());
  const ScenarioConfig f = load_scenario(kDir + "/faults_table3.toml");
  EXPECT_TRUE(f.faults.any());
  EXPECT_EQ(f.faults.centroid_outlier_fraction, 0.05);
  EXPECT_EQ(f.faults.centroid_outlier_sigma, 20.0);
  EXPECT_EQ(f.faults.misidentified_fraction, 0.02);
  EXPECT_EQ(f.faults.timestamp_jitter_s, 0.001);
  // Every key optional: one key alone, the rest at their defaults.
  const ScenarioConfig one = parse_scenario(with_faults("nan_fraction = 0.5"), "one.toml");
  EXPECT_EQ(one.faults.nan_fraction, 0.5);
  EXPECT_EQ(one.faults.duplicate_fraction, 0.0);
  EXPECT_EQ(one.faults.late_by_s, FaultConfig{}.late_by_s);
}

// Each key's bound is checked at load, and the message names the file, line and key.
TEST(FaultsScenario, EveryKeyIsBoundedWithFileLineAndKey) {
  struct Case {
    const char* line;
    const char* key;
    const char* bound;
  };
  const Case cases[] = {
      {"centroid_outlier_fraction = 1.5", "faults.centroid_outlier_fraction", "0..1"},
      {"centroid_outlier_sigma = 0", "faults.centroid_outlier_sigma", "0 < value <= 1000"},
      {"misidentified_fraction = -0.1", "faults.misidentified_fraction", "0..1"},
      {"tracker_dropout_fraction = 2", "faults.tracker_dropout_fraction", "0..1"},
      {"tracker_dropout_s = 601", "faults.tracker_dropout_s", "0 < value <= 600 s"},
      {"tracker_stuck_fraction = 1.01", "faults.tracker_stuck_fraction", "0..1"},
      {"tracker_stuck_s = -1", "faults.tracker_stuck_s", "0 < value <= 600 s"},
      {"gps_outage_fraction = 3", "faults.gps_outage_fraction", "0..1"},
      {"gps_outage_s = 0", "faults.gps_outage_s", "0 < value <= 600 s"},
      {"gps_jump_fraction = -1", "faults.gps_jump_fraction", "0..1"},
      {"gps_jump_m = 2e6", "faults.gps_jump_m", "0 < value <= 1e+06 m"},
      {"duplicate_fraction = 1.1", "faults.duplicate_fraction", "0..1"},
      {"reorder_fraction = -0.5", "faults.reorder_fraction", "0..1"},
      {"late_fraction = 7", "faults.late_fraction", "0..1"},
      {"late_by_s = 0", "faults.late_by_s", "0 < value <= 600 s"},
      {"timestamp_jitter_s = 1.5", "faults.timestamp_jitter_s", "0..1 s"},
      {"nan_fraction = 1.0001", "faults.nan_fraction", "0..1"},
      {"start_s = -1", "faults.start_s", "0..1e9 s"},
  };
  const std::string base = read_text(kDir + "/table3.toml");
  const int section_line = static_cast<int>(std::count(base.begin(), base.end(), '\n')) + 2;  // "[faults]"
  for (const Case& c : cases) {
    const std::string e = error_of(with_faults(std::string("# one line before the key\n") + c.line));
    EXPECT_TRUE(contains(e, "bad.toml:" + std::to_string(section_line + 2) + ": ")) << e;
    EXPECT_TRUE(contains(e, std::string(c.key) + ": expected " + c.bound)) << c.line << ": " << e;
  }
  const std::string typo = error_of(with_faults("nan_fractoin = 0.1"));
  EXPECT_TRUE(contains(typo, "faults.nan_fractoin: unknown key")) << typo;
  const std::string type = error_of(with_faults("late_by_s = \"one\""));
  EXPECT_TRUE(contains(type, "faults.late_by_s: expected a number, got a string")) << type;
}

TEST(Faults, NoFaultsChangeNothing) {
  const Fixture& fx = fixture();
  VariantData v = fx.clean;
  const FaultLog log = apply_faults(fx.cfg, v);
  EXPECT_TRUE(log.records.empty());
  EXPECT_TRUE(same_outputs(v, fx.clean));
  // And generating a variant does not depend on a [faults] section: the fault stream is its own.
  ScenarioConfig with = fx.cfg;
  with.faults.nan_fraction = 0.5;
  EXPECT_TRUE(same_outputs(Simulator(with).run_variant(3), fx.clean));
}

TEST(Faults, OneKindDoesNotShiftAnothersDrawsAndSeedsReproduce) {
  const Fixture& fx = fixture();
  FaultConfig nan;
  nan.nan_fraction = 0.05;
  FaultConfig both = nan;
  both.centroid_outlier_fraction = 0.2;
  const auto [v1, l1] = fx.faulted(nan);
  const auto [v2, l2] = fx.faulted(nan);
  EXPECT_TRUE(same_outputs(v1, v2));
  const auto [v3, l3] = fx.faulted(both);
  std::vector<SampleId> a, b;
  for (const FaultRecord& r : l1.records) a.push_back(r.sample);
  for (const FaultRecord& r : l3.records) {
    if (r.kind == FaultKind::kNan) b.push_back(r.sample);
  }
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, b);
  // Another variant draws other faults.
  ScenarioConfig c = fx.cfg;
  c.faults = nan;
  VariantData other = fx.sim.run_variant(4);
  const FaultLog l4 = apply_faults(c, other);
  std::vector<SampleId> d;
  for (const FaultRecord& r : l4.records) d.push_back(r.sample);
  EXPECT_NE(a, d);
}

TEST(Faults, CentroidOutliersMoveTheChosenCentroidsByTheirSize) {
  const Fixture& fx = fixture();
  FaultConfig f;
  f.centroid_outlier_fraction = 0.05;
  const auto [v, log] = fx.faulted(f);
  const double size = 20.0 * centroid_sigma_rad(fx.cfg) * fx.cfg.camera.focal_length_m;
  // Table 3: 5 arcsec of tracker dominate (reading 0.18", GPS 0.9", catalogue 0.18").
  EXPECT_NEAR(centroid_sigma_rad(fx.cfg) / kRadPerArcsec, 5.09, 0.01);
  const std::size_t n = log.count(FaultKind::kCentroidOutlier);
  EXPECT_NEAR(static_cast<double>(n), 0.05 * static_cast<double>(v.centroids.size()), 4.0 * std::sqrt(0.05 * 576));
  std::set<std::pair<std::uint32_t, std::uint32_t>> hit;
  for (const FaultRecord& r : log.records) hit.insert({r.sample.image_id, r.sample.id});
  ASSERT_EQ(v.centroids.size(), fx.clean.centroids.size());
  for (std::size_t i = 0; i < v.centroids.size(); ++i) {
    const MarkerCentroid& a = v.centroids[i];
    const MarkerCentroid& b = fx.clean.centroids[i];
    const double moved = std::hypot(a.x_m - b.x_m, a.y_m - b.y_m);
    if (hit.count({a.image_id, a.marker_id}) != 0) {
      EXPECT_NEAR(moved, size, 1e-12);
    } else {
      EXPECT_EQ(moved, 0.0);
    }
  }
}

TEST(Faults, MisidentifiedMarkersCarryAnotherMarkersImage) {
  const Fixture& fx = fixture();
  FaultConfig f;
  f.misidentified_fraction = 0.3;
  const auto [v, log] = fx.faulted(f);
  ASSERT_GT(log.count(FaultKind::kMisidentified), 5u);
  std::map<std::pair<std::uint32_t, std::uint32_t>, const MarkerCentroid*> clean;
  for (const MarkerCentroid& c : fx.clean.centroids) clean[{c.image_id, c.marker_id}] = &c;
  std::size_t changed = 0;
  for (const MarkerCentroid& c : v.centroids) {
    const MarkerCentroid& was = *clean.at({c.image_id, c.marker_id});
    changed += (c.x_m != was.x_m || c.y_m != was.y_m) ? 1 : 0;
  }
  EXPECT_EQ(changed, log.count(FaultKind::kMisidentified));
  for (const FaultRecord& r : log.records) {
    const std::uint32_t other = static_cast<std::uint32_t>(r.value);
    EXPECT_NE(other, r.sample.id);
    EXPECT_TRUE(r.sample.id == 100 * (r.sample.id / 100) + 1 || r.sample.id == 100 * (r.sample.id / 100) + 16)
        << "only catalogued markers are misidentified: " << r.sample.id;
    for (const MarkerCentroid& c : v.centroids) {
      if (c.image_id == r.sample.image_id && c.marker_id == r.sample.id) {
        EXPECT_EQ(c.x_m, clean.at({r.sample.image_id, other})->x_m);
        EXPECT_EQ(c.y_m, clean.at({r.sample.image_id, other})->y_m);
      }
    }
  }
}

TEST(Faults, DropoutsAndOutagesRemoveTheSamplesAroundTheirExposure) {
  const Fixture& fx = fixture();
  FaultConfig f;
  f.tracker_dropout_fraction = 0.2;
  f.gps_outage_fraction = 0.2;
  const auto [v, log] = fx.faulted(f);
  const std::size_t drop = log.count(FaultKind::kTrackerDropout), out = log.count(FaultKind::kGpsOutage);
  ASSERT_GT(log.events[static_cast<std::size_t>(FaultKind::kTrackerDropout)], 0u);
  ASSERT_GT(log.events[static_cast<std::size_t>(FaultKind::kGpsOutage)], 0u);
  EXPECT_EQ(v.star_tracker.size() + drop, fx.clean.star_tracker.size());
  EXPECT_EQ(v.gps.size() + out, fx.clean.gps.size());
  // 2 s at 4 Hz: 9 samples an image (fewer where two images' windows overlap); 6 s at 2 Hz: 13.
  EXPECT_LE(drop, 9u * log.events[static_cast<std::size_t>(FaultKind::kTrackerDropout)]);
  EXPECT_LE(out, 13u * log.events[static_cast<std::size_t>(FaultKind::kGpsOutage)]);
  for (const FaultRecord& r : log.records) {
    bool near_its_image = false;
    for (const ExposureTruth& e : v.truth.exposures) {
      const double half = r.kind == FaultKind::kTrackerDropout ? 1.0 : 3.0;
      near_its_image |= e.image_id == static_cast<std::uint32_t>(r.value) && std::abs(r.sample.t_s - e.t_s) <= half;
    }
    EXPECT_TRUE(near_its_image) << to_string(r.kind) << " at " << r.sample.t_s;
  }
}

TEST(Faults, AStuckTrackerRepeatsTheAttitudeBeforeItsWindow) {
  const Fixture& fx = fixture();
  FaultConfig f;
  f.tracker_stuck_fraction = 0.2;
  const auto [v, log] = fx.faulted(f);
  ASSERT_GT(log.count(FaultKind::kTrackerStuck), 0u);
  // 1 s either side of the exposure at 4 Hz: 8 samples an image.
  EXPECT_EQ(log.count(FaultKind::kTrackerStuck), 8u * log.events[static_cast<std::size_t>(FaultKind::kTrackerStuck)]);
  for (const FaultRecord& r : log.records) {
    const auto at = [&](const VariantData& d, double t) {
      return *std::find_if(d.star_tracker.begin(), d.star_tracker.end(),
                           [&](const StarTrackerSample& s) { return s.t_s == t; });
    };
    // The clean attitude of the last sample at or before exposure - 1 s.
    const double exposure = std::find_if(v.truth.exposures.begin(), v.truth.exposures.end(), [&](const ExposureTruth& e) {
                              return e.image_id == static_cast<std::uint32_t>(r.value);
                            })->t_s;
    const StarTrackerSample held = at(fx.clean, std::floor((exposure - 1.0) * 4.0) / 4.0);
    EXPECT_GT(r.sample.t_s, exposure - 1.0);
    EXPECT_LE(r.sample.t_s, exposure + 1.0);
    EXPECT_EQ(at(v, r.sample.t_s).q_IE.coeffs(), held.q_IE.coeffs());
    EXPECT_NE(at(v, r.sample.t_s).q_IE.coeffs(), at(fx.clean, r.sample.t_s).q_IE.coeffs());
  }
  // Unchanged outside the windows.
  std::set<double> stuck;
  for (const FaultRecord& r : log.records) stuck.insert(r.sample.t_s);
  for (std::size_t i = 0; i < v.star_tracker.size(); ++i) {
    if (stuck.count(v.star_tracker[i].t_s) == 0) {
      EXPECT_EQ(v.star_tracker[i].q_IE.coeffs(), fx.clean.star_tracker[i].q_IE.coeffs());
    }
  }
}

TEST(Faults, GpsJumpsAreSingleWildFixesOfTheirSize) {
  const Fixture& fx = fixture();
  FaultConfig f;
  f.gps_jump_fraction = 0.3;
  const auto [v, log] = fx.faulted(f);
  ASSERT_GT(log.count(FaultKind::kGpsJump), 10u);
  std::size_t moved = 0;
  bool previous = false;
  for (std::size_t i = 0; i < v.gps.size(); ++i) {
    const double d = (v.gps[i].R_J - fx.clean.gps[i].R_J).norm();
    const bool jumped = d > 0.0;
    if (jumped) {
      EXPECT_NEAR(d, 1000.0, 1e-6);
    }
    EXPECT_FALSE(jumped && previous) << "two wild fixes in a row at " << i;
    previous = jumped;
    moved += jumped ? 1 : 0;
  }
  EXPECT_EQ(moved, log.count(FaultKind::kGpsJump));
}

TEST(Faults, NanSamplesAreNaNInOneValue) {
  const Fixture& fx = fixture();
  FaultConfig f;
  f.nan_fraction = 0.02;
  const auto [v, log] = fx.faulted(f);
  std::size_t q = 0, g = 0, c = 0;
  for (const StarTrackerSample& s : v.star_tracker) q += std::isnan(s.q_IE.w()) ? 1 : 0;
  for (const GpsFix& s : v.gps) g += std::isnan(s.R_J.x()) ? 1 : 0;
  for (const MarkerCentroid& s : v.centroids) c += std::isnan(s.x_m) ? 1 : 0;
  EXPECT_EQ(q, log.count(FaultKind::kNan, kInputIndex<StarTrackerSample>));
  EXPECT_EQ(g, log.count(FaultKind::kNan, kInputIndex<GpsFix>));
  EXPECT_EQ(c, log.count(FaultKind::kNan, kInputIndex<MarkerCentroid>));
  EXPECT_GT(q, 0u);
  EXPECT_GT(g, 0u);
  EXPECT_GT(c, 0u);
}

TEST(Faults, JitterMovesEveryStampAndAnImagesCentroidsTogether) {
  const Fixture& fx = fixture();
  FaultConfig f;
  f.timestamp_jitter_s = 0.001;
  const auto [v, log] = fx.faulted(f);
  EXPECT_EQ(log.count(FaultKind::kJitter),
            fx.clean.star_tracker.size() + fx.clean.gps.size() + fx.clean.centroids.size());
  double sum2 = 0.0;
  for (std::size_t i = 0; i < v.star_tracker.size(); ++i) {
    const double dt = log.records[i].value;
    EXPECT_EQ(v.star_tracker[i].t_s, fx.clean.star_tracker[i].t_s + dt);
    sum2 += dt * dt;
  }
  EXPECT_NEAR(std::sqrt(sum2 / static_cast<double>(v.star_tracker.size())), 0.001, 0.0002);
  std::map<std::uint32_t, double> per_image;
  for (std::size_t i = 0; i < v.centroids.size(); ++i) {
    const double dt = v.centroids[i].t_exposure_s - fx.clean.centroids[i].t_exposure_s;
    const auto [it, fresh] = per_image.try_emplace(v.centroids[i].image_id, dt);
    if (!fresh) {
      EXPECT_EQ(dt, it->second);
    }
  }
}

// Delivery faults: the same samples (and the duplicates) in another order.
TEST(Faults, DuplicatesFollowTheirOriginal) {
  const Fixture& fx = fixture();
  FaultConfig f;
  f.duplicate_fraction = 0.05;
  const auto [v, log] = fx.faulted(f);
  EXPECT_EQ(v.star_tracker.size(), fx.clean.star_tracker.size() + log.count(FaultKind::kDuplicate, 0));
  EXPECT_EQ(v.gps.size(), fx.clean.gps.size() + log.count(FaultKind::kDuplicate, 1));
  EXPECT_EQ(v.centroids.size(), fx.clean.centroids.size() + log.count(FaultKind::kDuplicate, 2));
  std::size_t twins = 0;
  for (std::size_t i = 1; i < v.gps.size(); ++i) {
    twins += same(v.gps[i], v.gps[i - 1]) ? 1 : 0;
  }
  EXPECT_EQ(twins, log.count(FaultKind::kDuplicate, 1));
}

TEST(Faults, ReorderedAndLateSamplesArriveAfterLaterStampedOnes) {
  const Fixture& fx = fixture();
  for (const FaultKind kind : {FaultKind::kReorder, FaultKind::kLate}) {
    FaultConfig f;
    (kind == FaultKind::kReorder ? f.reorder_fraction : f.late_fraction) = 0.05;
    const auto [v, log] = fx.faulted(f);
    ASSERT_GT(log.count(kind, 0), 10u) << to_string(kind);
    // Same samples, other order.
    EXPECT_TRUE(same_bytes(sorted_by_time(v.star_tracker), fx.clean.star_tracker));
    EXPECT_TRUE(same_bytes(sorted_by_time(v.gps), fx.clean.gps));
    // Each moved tracker sample and fix is preceded by a later-stamped one; the others are in order.
    std::set<double> moved;
    for (const FaultRecord& r : log.records) {
      if (r.sample.input == 0) moved.insert(r.sample.t_s);
    }
    double latest = -1.0;
    std::size_t overtaken = 0;
    const std::vector<StarTrackerSample>& st = v.star_tracker;
    for (std::size_t p = 0; p < st.size(); ++p) {
      if (st[p].t_s < latest) {
        ++overtaken;
        EXPECT_EQ(moved.count(st[p].t_s), 1u) << st[p].t_s;
        // Late: behind every sample stamped up to late_by_s after it, before the first one stamped later.
        if (kind == FaultKind::kLate) {
          EXPECT_LE(st[p - 1].t_s, st[p].t_s + f.late_by_s);
          EXPECT_TRUE(p + 1 == st.size() || st[p + 1].t_s > st[p].t_s + f.late_by_s) << st[p].t_s;
        }
      }
      latest = std::max(latest, st[p].t_s);
    }
    EXPECT_EQ(overtaken, moved.size()) << to_string(kind);
  }
}

// The playback releases a moved sample with the one ahead of it: the first
// tick at or after both stamps.
TEST(Faults, PlaybackIsFirstInFirstOut) {
  VariantData v;
  v.star_tracker = {{1.0, Quat::Identity(), 0}, {0.5, Quat::Identity(), 0}, {0.75, Quat::Identity(), 0}};
  std::vector<std::pair<double, double>> delivered;  // (tick, stamp)
  PlaybackCursor c;
  for (const double tick : tick_times(v, 0.25, 0.25)) {
    deliver_until(v, tick, c, [&]<class S>(const S& s) { delivered.emplace_back(tick, InputTraits<S>::time_of(s)); });
  }
  EXPECT_EQ(tick_times(v, 0.25, 0.25), (std::vector<double>{0.5, 0.75, 1.0, 1.25}));
  EXPECT_EQ(delivered, (std::vector<std::pair<double, double>>{{1.0, 1.0}, {1.0, 0.5}, {1.0, 0.75}}));
}
