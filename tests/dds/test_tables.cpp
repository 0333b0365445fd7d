// Every table of the DDS adapter checked whole:
//  - the QoS of every (topic, role) against the table documented in
//    fsw/dds/qos.cpp and docs/dds.md (written out below, independently of the
//    code), both as qos_spec() returns it and as Cyclone applied it to real
//    entities;
//  - CalibrationConfig <-> RunSetup: every field with a distinct value, so that
//    a dropped, swapped or mis-typed field is caught; and what task_config()
//    makes of it; the physical range of every field (docs/dds.md "Rogue
//    writers", written out below) at both ends; same_content on every field;
//  - TaskHealth: every counter and level with a distinct value on the wire;
//  - CalibrationEstimate: every field.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <string>
#include <unistd.h>
#include <vector>

#include "calib/core/rotations.hpp"
#include "calib/dds/convert.hpp"
#include "calib/dds/entities.hpp"
#include "calib/dds/environment.hpp"
#include "calib/dds/qos.hpp"

namespace calib::dds {
namespace {

std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }

// ------------------------------------------------------------------ QoS

// One row of the documented table, for one role.
struct Expected {
  bool reliable;
  bool keep_all;
  std::int32_t depth;          // keep-last depth (unused for keep-all)
  bool transient_local;
  std::int32_t ds_depth;       // durability-service keep-last depth (transient-local only)
  dds_duration_t max_blocking; // writers only
};

constexpr dds_duration_t kSim = DDS_SECS(10);     // the sim's writers
constexpr dds_duration_t kTask = DDS_MSECS(100);  // the task's writers

struct Row {
  TopicId id;
  const char* name;
  Expected writer;
  Expected reader;
};

// docs/dds.md, "QoS": writer | reader.
const Row kTable[] = {
    {TopicId::kStarTracker, "star tracker", {true, true, 0, false, 0, kSim}, {true, true, 0, false, 0, 0}},
    {TopicId::kGps, "gps", {true, true, 0, false, 0, kSim}, {true, true, 0, false, 0, 0}},
    {TopicId::kCentroid, "centroid", {true, true, 0, false, 0, kSim}, {true, true, 0, false, 0, 0}},
    {TopicId::kTick, "sim tick", {true, true, 0, false, 0, kSim}, {true, true, 0, false, 0, 0}},
    {TopicId::kAck, "tick ack", {true, false, 1, true, 1, kTask}, {true, true, 0, true, 1, 0}},
    {TopicId::kConfig, "config", {true, false, 1, true, 1, kSim}, {true, false, 1, true, 1, 0}},
    {TopicId::kCatalogue, "catalogue", {true, false, 1, true, 1, kSim}, {true, false, 1, true, 1, 0}},
    {TopicId::kEstimate, "estimate", {true, false, 32, true, 1, kTask}, {true, true, 0, true, 1, 0}},
    {TopicId::kHealth, "health", {true, false, 32, true, 1, kTask}, {true, true, 0, true, 1, 0}},
    {TopicId::kTruth, "truth", {true, false, 1, true, 1, kSim}, {true, true, 0, true, 1, 0}},
    {TopicId::kExposureTruth, "exposure truth", {true, true, 0, false, 0, kSim}, {true, true, 0, false, 0, 0}},
};

void expect_spec(const QosSpec& s, const Expected& e, bool writer, const std::string& what) {
  EXPECT_EQ(s.reliable, e.reliable) << what;
  EXPECT_EQ(s.keep_all, e.keep_all) << what;
  if (!e.keep_all) {
    EXPECT_EQ(s.depth, e.depth) << what;
  }
  EXPECT_EQ(s.transient_local, e.transient_local) << what;
  if (e.transient_local) {
    EXPECT_EQ(s.durability_service_depth, e.ds_depth) << what;
  }
  if (writer) {
    EXPECT_EQ(s.max_blocking, e.max_blocking) << what;
  }
}

// The policies Cyclone reports for an entity (or a dds_qos_t). The durability
// service is a writer-side policy (a reader's QoS need not report it).
void expect_qos(const dds_qos_t* q, const Expected& e, bool writer, const std::string& what, bool check_ds = true) {
  dds_reliability_kind_t rk{};
  dds_duration_t blocking{};
  ASSERT_TRUE(dds_qget_reliability(q, &rk, &blocking)) << what;
  EXPECT_EQ(rk, e.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT) << what;
  if (writer) {
    EXPECT_EQ(blocking, e.max_blocking) << what;
  }
  dds_history_kind_t hk{};
  std::int32_t depth = 0;
  ASSERT_TRUE(dds_qget_history(q, &hk, &depth)) << what;
  EXPECT_EQ(hk, e.keep_all ? DDS_HISTORY_KEEP_ALL : DDS_HISTORY_KEEP_LAST) << what;
  if (!e.keep_all) {
    EXPECT_EQ(depth, e.depth) << what;
  }
  dds_durability_kind_t dk{};
  ASSERT_TRUE(dds_qget_durability(q, &dk)) << what;
  EXPECT_EQ(dk, e.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE) << what;
  if (e.transient_local && check_ds) {
    dds_duration_t cleanup{};
    std::int32_t ds_depth = 0, ms = 0, mi = 0, mspi = 0;
    ASSERT_TRUE(dds_qget_durability_service(q, &cleanup, &hk, &ds_depth, &ms, &mi, &mspi)) << what;
    EXPECT_EQ(hk, DDS_HISTORY_KEEP_LAST) << what;
    EXPECT_EQ(ds_depth, e.ds_depth) << what;
  }
}

TEST(QosTable, EveryTopicAndRoleIsTheDocumentedTable) {
  static_assert(sizeof kTable / sizeof kTable[0] == kTopicCount, "one row per topic");
  for (const Row& r : kTable) {
    const std::string w = std::string(r.name) + " writer", rd = std::string(r.name) + " reader";
    expect_spec(qos_spec(r.id, Role::kWriter), r.writer, true, w);
    expect_spec(qos_spec(r.id, Role::kReader), r.reader, false, rd);
    // The topic's QoS (the default for both ends) is the writer's.
    expect_spec(qos_spec(r.id, Role::kTopic), r.writer, true, std::string(r.name) + " topic");
    // And the dds_qos_t built from each spec carries it.
    const Qos qw = make_qos(r.id, Role::kWriter);
    const Qos qr = make_qos(r.id, Role::kReader);
    ASSERT_NE(qw.get(), nullptr);
    ASSERT_NE(qr.get(), nullptr);
    expect_qos(qw.get(), r.writer, true, w + " (dds_qos_t)");
    expect_qos(qr.get(), r.reader, false, rd + " (dds_qos_t)");
  }
}

class QosEntities : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string tag = "tables-" + std::to_string(getpid());
    setenv("CALIB_DDS_TAG", tag.c_str(), 1);
    ensure_cyclone_config();
  }
};

template <class Msg>
void check_entities(const Participant& p) {
  const Row* row = nullptr;
  for (const Row& r : kTable)
    if (r.id == TopicOf<Msg>::id) row = &r;
  ASSERT_NE(row, nullptr);
  const Topic t = Topic::of<Msg>(p);
  const Writer<Msg> w(p, t);
  const Reader<Msg> r(p, t);
  ASSERT_TRUE(t.ok() && w.ok() && r.ok()) << row->name;
  Qos q;
  ASSERT_EQ(dds_get_qos(w.get(), q.get()), DDS_RETCODE_OK);
  expect_qos(q.get(), row->writer, true, std::string(row->name) + " writer entity");
  ASSERT_EQ(dds_get_qos(r.get(), q.get()), DDS_RETCODE_OK);
  expect_qos(q.get(), row->reader, false, std::string(row->name) + " reader entity", false);
}

// What Cyclone applied to real entities, for every topic (two ends each).
TEST_F(QosEntities, CycloneAppliesTheTableToEveryEntity) {
  Participant p(171);
  ASSERT_TRUE(p.ok()) << dds_strretcode(p.error());
  check_entities<calib_msg_StarTrackerAttitude>(p);
  check_entities<calib_msg_GpsFix>(p);
  check_entities<calib_msg_CentroidBatch>(p);
  check_entities<calib_msg_SimTick>(p);
  check_entities<calib_msg_TickAck>(p);
  check_entities<calib_msg_CalibrationConfig>(p);
  check_entities<calib_msg_MarkerCatalogue>(p);
  check_entities<calib_msg_CalibrationEstimate>(p);
  check_entities<calib_msg_TaskHealth>(p);
  check_entities<calib_msg_Truth>(p);
}

// ------------------------------------------------------------------ CalibrationConfig

// Every field distinct from every other (and from its default).
RunSetup distinct_setup() {
  RunSetup s;
  s.camera.focal_length_m = 6.01;
  s.camera.half_width_x_m = 0.1011;
  s.camera.half_width_y_m = 0.0977;
  s.C_EK_model = rot_exp(Vec3(0.11, -0.23, 0.37));
  s.eop.epoch_jd_utc = 2461213.25;
  s.eop.tai_minus_utc_s = 37.5;
  s.eop.ut1_minus_utc_s = -0.1234;
  s.eop.xp_rad = 1.1e-6;
  s.eop.yp_rad = 2.3e-6;
  s.n_trackers = 3;
  s.noise.star_tracker_sigma_rad = Vec3(1.1e-5, 2.2e-5, 3.3e-5);
  s.noise.gps_sigma_m = 3.3;
  s.noise.catalogue_sigma_m = 0.58;
  s.noise.image_sigma_m = 5.2e-6;
  s.noise.focal_rel_sigma = 0.0025;
  s.onboard.gate_nis = 19.5;
  s.onboard.theta_random_walk = Vec3(2.5e-15, 1.25e-15, 7.5e-15);
  s.onboard.pair_gate = 17.25;
  s.onboard.harmonics = 2;
  s.onboard.recovery_gated_markers = 6;
  s.onboard.harmonic_period_s = 5891.5;
  s.onboard.harmonic_sigma_rad = 4.5e-5;
  s.onboard.theta_rate_sigma_rad_per_s = 3.25e-10;
  s.catalogue_count = 77;
  return s;
}

void expect_same_setup(const RunSetup& a, const RunSetup& b) {
  EXPECT_EQ(bits(a.camera.focal_length_m), bits(b.camera.focal_length_m));
  EXPECT_EQ(bits(a.camera.half_width_x_m), bits(b.camera.half_width_x_m));
  EXPECT_EQ(bits(a.camera.half_width_y_m), bits(b.camera.half_width_y_m));
  for (int i = 0; i < 9; ++i) EXPECT_EQ(bits(a.C_EK_model(i / 3, i % 3)), bits(b.C_EK_model(i / 3, i % 3))) << i;
  EXPECT_EQ(bits(a.eop.epoch_jd_utc), bits(b.eop.epoch_jd_utc));
  EXPECT_EQ(bits(a.eop.tai_minus_utc_s), bits(b.eop.tai_minus_utc_s));
  EXPECT_EQ(bits(a.eop.ut1_minus_utc_s), bits(b.eop.ut1_minus_utc_s));
  EXPECT_EQ(bits(a.eop.xp_rad), bits(b.eop.xp_rad));
  EXPECT_EQ(bits(a.eop.yp_rad), bits(b.eop.yp_rad));
  EXPECT_EQ(a.n_trackers, b.n_trackers);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(bits(a.noise.star_tracker_sigma_rad(i)), bits(b.noise.star_tracker_sigma_rad(i))) << i;
  }
  EXPECT_EQ(bits(a.noise.gps_sigma_m), bits(b.noise.gps_sigma_m));
  EXPECT_EQ(bits(a.noise.catalogue_sigma_m), bits(b.noise.catalogue_sigma_m));
  EXPECT_EQ(bits(a.noise.image_sigma_m), bits(b.noise.image_sigma_m));
  EXPECT_EQ(bits(a.noise.focal_rel_sigma), bits(b.noise.focal_rel_sigma));
  EXPECT_EQ(bits(a.onboard.gate_nis), bits(b.onboard.gate_nis));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(bits(a.onboard.theta_random_walk(i)), bits(b.onboard.theta_random_walk(i))) << i;
  EXPECT_EQ(bits(a.onboard.pair_gate), bits(b.onboard.pair_gate));
  EXPECT_EQ(a.onboard.harmonics, b.onboard.harmonics);
  EXPECT_EQ(a.onboard.recovery_gated_markers, b.onboard.recovery_gated_markers);
  EXPECT_EQ(bits(a.onboard.harmonic_period_s), bits(b.onboard.harmonic_period_s));
  EXPECT_EQ(bits(a.onboard.harmonic_sigma_rad), bits(b.onboard.harmonic_sigma_rad));
  EXPECT_EQ(bits(a.onboard.theta_rate_sigma_rad_per_s), bits(b.onboard.theta_rate_sigma_rad_per_s));
  EXPECT_EQ(a.catalogue_count, b.catalogue_count);
}

TEST(ConfigTable, EveryFieldCrossesTheWireToItsOwnField) {
  const RunSetup s = distinct_setup();
  calib_msg_CalibrationConfig m{};
  to_msg(s, 4242, "distinct", m);
  // The wire fields themselves (an error made twice, in to_msg and from_msg, would round-trip).
  EXPECT_EQ(m.run_id, 4242u);
  EXPECT_EQ(bits(m.focal_length), bits(s.camera.focal_length_m));
  EXPECT_EQ(bits(m.half_width_x), bits(s.camera.half_width_x_m));
  EXPECT_EQ(bits(m.half_width_y), bits(s.camera.half_width_y_m));
  for (int i = 0; i < 9; ++i) EXPECT_EQ(bits(m.C_EK_model[i]), bits(s.C_EK_model(i / 3, i % 3))) << "row-major " << i;
  EXPECT_EQ(bits(m.epoch_jd_utc), bits(s.eop.epoch_jd_utc));
  EXPECT_EQ(bits(m.tai_minus_utc), bits(s.eop.tai_minus_utc_s));
  EXPECT_EQ(bits(m.ut1_minus_utc), bits(s.eop.ut1_minus_utc_s));
  EXPECT_EQ(bits(m.xp), bits(s.eop.xp_rad));
  EXPECT_EQ(bits(m.yp), bits(s.eop.yp_rad));
  EXPECT_EQ(m.n_trackers, 3u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(bits(m.star_tracker_sigma[i]), bits(s.noise.star_tracker_sigma_rad(i))) << i;
  EXPECT_EQ(bits(m.gps_sigma), bits(s.noise.gps_sigma_m));
  EXPECT_EQ(bits(m.catalogue_sigma), bits(s.noise.catalogue_sigma_m));
  EXPECT_EQ(bits(m.image_sigma), bits(s.noise.image_sigma_m));
  EXPECT_EQ(bits(m.focal_rel_sigma), bits(s.noise.focal_rel_sigma));
  EXPECT_EQ(bits(m.gate_nis), bits(s.onboard.gate_nis));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(bits(m.theta_random_walk[i]), bits(s.onboard.theta_random_walk(i))) << i;
  EXPECT_EQ(bits(m.pair_gate), bits(s.onboard.pair_gate));
  EXPECT_EQ(m.harmonics, 2u);
  EXPECT_EQ(m.recovery_gated_markers, 6u);
  EXPECT_EQ(bits(m.harmonic_period), bits(s.onboard.harmonic_period_s));
  EXPECT_EQ(bits(m.harmonic_sigma), bits(s.onboard.harmonic_sigma_rad));
  EXPECT_EQ(bits(m.theta_rate_sigma), bits(s.onboard.theta_rate_sigma_rad_per_s));
  EXPECT_EQ(m.catalogue_count, 77u);
  EXPECT_STREQ(m.scenario, "distinct");

  RunSetup back;
  ASSERT_EQ(from_msg(m, back), Status::kOk);
  expect_same_setup(back, s);
}

TEST(ConfigTable, EveryNonFiniteFieldIsRefused) {
  const RunSetup s = distinct_setup();
  calib_msg_CalibrationConfig good{};
  to_msg(s, 1, nullptr, good);
  using M = calib_msg_CalibrationConfig;
  double M::*const fields[] = {&M::focal_length, &M::half_width_x,  &M::half_width_y, &M::epoch_jd_utc,
                               &M::tai_minus_utc, &M::ut1_minus_utc, &M::xp,           &M::yp,
                               &M::gps_sigma,     &M::catalogue_sigma, &M::image_sigma, &M::focal_rel_sigma,
                               &M::gate_nis,      &M::pair_gate,
                               &M::harmonic_period, &M::harmonic_sigma, &M::theta_rate_sigma};
  const auto nan = std::numeric_limits<double>::quiet_NaN();
  int k = 0;
  for (double M::*f : fields) {
    calib_msg_CalibrationConfig m = good;
    m.*f = nan;
    RunSetup out;
    EXPECT_EQ(from_msg(m, out), Status::kNonFinite) << "scalar field " << k++;
  }
  for (int i = 0; i < 9; ++i) {
    calib_msg_CalibrationConfig m = good;
    m.C_EK_model[i] = INFINITY;
    RunSetup out;
    EXPECT_EQ(from_msg(m, out), Status::kNonFinite) << "C_EK_model " << i;
  }
  for (int i = 0; i < 3; ++i) {
    calib_msg_CalibrationConfig m = good;
    m.star_tracker_sigma[i] = nan;
    RunSetup out;
    EXPECT_EQ(from_msg(m, out), Status::kNonFinite) << "star_tracker_sigma " << i;
  }
  for (int i = 0; i < 3; ++i) {
    calib_msg_CalibrationConfig m = good;
    m.theta_random_walk[i] = nan;
    RunSetup out;
    EXPECT_EQ(from_msg(m, out), Status::kNonFinite) << "theta_random_walk " << i;
  }
  calib_msg_CalibrationConfig m = good;
  m.catalogue_count = calib_msg_MAX_CATALOGUE + 1;
  RunSetup out;
  EXPECT_EQ(from_msg(m, out), Status::kBadParameter);
  m.catalogue_count = calib_msg_MAX_CATALOGUE;
  EXPECT_EQ(from_msg(m, out), Status::kOk);
}

// The documented limits (docs/dds.md "Rogue writers"), written out here.
using M = calib_msg_CalibrationConfig;
struct LimitRow {
  const char* field;
  std::function<double&(M&)> at;
  double lo, hi;
};
std::vector<LimitRow> documented_limits() {
  const double polar = 2.0 * kRadPerArcsec;
  return {
      {"focal_length", [](M& m) -> double& { return m.focal_length; }, 0.01, 50.0},
      {"half_width_x", [](M& m) -> double& { return m.half_width_x; }, 1e-4, 1.0},
      {"half_width_y", [](M& m) -> double& { return m.half_width_y; }, 1e-4, 1.0},
      {"epoch_jd_utc", [](M& m) -> double& { return m.epoch_jd_utc; }, 2440587.5, 2488069.5},
      {"tai_minus_utc", [](M& m) -> double& { return m.tai_minus_utc; }, 0.0, 100.0},
      {"ut1_minus_utc", [](M& m) -> double& { return m.ut1_minus_utc; }, -1.0, 1.0},
      {"xp", [](M& m) -> double& { return m.xp; }, -polar, polar},
      {"yp", [](M& m) -> double& { return m.yp; }, -polar, polar},
      {"star_tracker_sigma[0]", [](M& m) -> double& { return m.star_tracker_sigma[0]; }, 0.0, 1e-3},
      {"star_tracker_sigma[1]", [](M& m) -> double& { return m.star_tracker_sigma[1]; }, 0.0, 1e-3},
      {"star_tracker_sigma[2]", [](M& m) -> double& { return m.star_tracker_sigma[2]; }, 0.0, 1e-3},
      {"gps_sigma", [](M& m) -> double& { return m.gps_sigma; }, 0.0, 100.0},
      {"catalogue_sigma", [](M& m) -> double& { return m.catalogue_sigma; }, 0.0, 100.0},
      {"image_sigma", [](M& m) -> double& { return m.image_sigma; }, 0.0, 1e-4},
      {"focal_rel_sigma", [](M& m) -> double& { return m.focal_rel_sigma; }, 0.0, 0.05},
      {"gate_nis", [](M& m) -> double& { return m.gate_nis; }, 0.0, 1e4},
      {"theta_random_walk[0]", [](M& m) -> double& { return m.theta_random_walk[0]; }, 0.0, 1e-10},
      {"theta_random_walk[1]", [](M& m) -> double& { return m.theta_random_walk[1]; }, 0.0, 1e-10},
      {"theta_random_walk[2]", [](M& m) -> double& { return m.theta_random_walk[2]; }, 0.0, 1e-10},
      {"pair_gate", [](M& m) -> double& { return m.pair_gate; }, 0.0, 1e4},
      // With motion states on (distinct_setup's): at least 600 s.
      {"harmonic_period", [](M& m) -> double& { return m.harmonic_period; }, 600.0, 1e6},
      {"harmonic_sigma", [](M& m) -> double& { return m.harmonic_sigma; }, 0.0, 1e-3},
      {"theta_rate_sigma", [](M& m) -> double& { return m.theta_rate_sigma; }, 0.0, 1e-8},
  };
}

TEST(ConfigTable, EveryFieldHasItsDocumentedPhysicalRange) {
  calib_msg_CalibrationConfig good{};
  to_msg(distinct_setup(), 1, nullptr, good);
  const double inf = std::numeric_limits<double>::infinity();
  for (const LimitRow& row : documented_limits()) {
    const auto with = [&](double v) {
      calib_msg_CalibrationConfig m = good;
      m.half_width_x = m.half_width_y = 0.005;  // within every focal length of the range
      row.at(m) = v;
      return m;
    };
    for (const double v : {row.lo, row.hi}) {
      RunSetup out;
      const char* why = "";
      EXPECT_EQ(from_msg(with(v), out, &why), Status::kOk) << row.field << " = " << v << ": " << why;
    }
    for (const double v : {std::nextafter(row.lo, -inf), std::nextafter(row.hi, inf)}) {
      RunSetup out;
      const char* why = "";
      EXPECT_EQ(from_msg(with(v), out, &why), Status::kBadParameter) << row.field << " = " << v;
      EXPECT_STREQ(why, row.field) << v;
    }
  }
  // A field of view of at most 90 degrees: half width up to the focal length.
  calib_msg_CalibrationConfig m = good;
  m.focal_length = 0.5;
  m.half_width_x = 0.5;
  RunSetup out;
  EXPECT_EQ(from_msg(m, out), Status::kOk);
  const char* why = "";
  m.half_width_y = std::nextafter(0.5, 1.0);
  EXPECT_EQ(from_msg(m, out, &why), Status::kBadParameter);
  EXPECT_STREQ(why, "half_width over focal_length");
  // The attack of issue 14: a 1 m reading error.
  m = good;
  m.image_sigma = 1.0;
  EXPECT_EQ(from_msg(m, out, &why), Status::kBadParameter);
  EXPECT_STREQ(why, "image_sigma");
  for (const std::uint32_t n : {0u, static_cast<std::uint32_t>(kMaxTrackers) + 1u}) {
    m = good;
    m.n_trackers = n;
    EXPECT_EQ(from_msg(m, out, &why), Status::kBadParameter);
    EXPECT_STREQ(why, "n_trackers");
  }
  // Harmonics: 0..2 per axis.
  m = good;
  m.harmonics = 3;
  EXPECT_EQ(from_msg(m, out, &why), Status::kBadParameter);
  EXPECT_STREQ(why, "harmonics");
  // The recovery: 0 (off) .. kMaxGatedMarkers.
  m = good;
  m.recovery_gated_markers = static_cast<std::uint32_t>(kMaxGatedMarkers) + 1u;
  EXPECT_EQ(from_msg(m, out, &why), Status::kBadParameter);
  EXPECT_STREQ(why, "recovery_gated_markers");
  m.recovery_gated_markers = static_cast<std::uint32_t>(kMaxGatedMarkers);
  EXPECT_EQ(from_msg(m, out, &why), Status::kOk);
  // Without motion states the period is not used: 0 is fine; with the rate alone it is needed.
  m = good;
  m.harmonic_sigma = 0.0;
  m.theta_rate_sigma = 0.0;
  m.harmonic_period = 0.0;
  EXPECT_EQ(from_msg(m, out, &why), Status::kOk) << why;
  m.theta_rate_sigma = 1e-10;
  EXPECT_EQ(from_msg(m, out, &why), Status::kBadParameter);
  EXPECT_STREQ(why, "harmonic_period");
}

TEST(ConfigTable, CatalogueMarkersMustBeOnTheEarthsSurface) {
  static calib_msg_MarkerCatalogue cat{};
  const Vec3 dir = Vec3(0.3, -0.5, 0.7).normalized();
  CatalogueEntry e[2] = {{101, 6371e3 * dir}, {116, 6371e3 * dir + Vec3(10.0, 0.0, 0.0)}};
  CatalogueEntry back[2];
  const double inf = std::numeric_limits<double>::infinity();
  for (const double r : {6.35e6, 6.39e6}) {
    e[1].r_J = Vec3(0.0, 0.0, r);
    ASSERT_EQ(to_msg(e, 2, 5, cat), Status::kOk);
    EXPECT_EQ(from_msg(cat, back, 2), 2) << r;
  }
  for (const double r : {std::nextafter(6.35e6, -inf), std::nextafter(6.39e6, inf)}) {
    e[1].r_J = Vec3(0.0, 0.0, r);
    ASSERT_EQ(to_msg(e, 2, 5, cat), Status::kOk);
    const char* why = "";
    EXPECT_EQ(from_msg(cat, back, 2, &why), -1) << r;
    EXPECT_STREQ(why, "r_J not on the Earth's surface");
  }
}

// same_content tells a repeat of the run's config from any change, field by field.
TEST(ConfigTable, SameContentSeesEveryField) {
  calib_msg_CalibrationConfig a{};
  to_msg(distinct_setup(), 9, "distinct", a);
  EXPECT_TRUE(same_content(a, a));
  const auto differs = [&](const char* what, const std::function<void(M&)>& change) {
    calib_msg_CalibrationConfig b = a;
    change(b);
    EXPECT_FALSE(same_content(a, b)) << what;
    EXPECT_FALSE(same_content(b, a)) << what;
  };
  for (const LimitRow& row : documented_limits()) {
    differs(row.field, [&](M& m) { row.at(m) = std::nextafter(row.at(m), 1e9); });
  }
  for (int i = 0; i < 9; ++i) {
    differs("C_EK_model", [&](M& m) { m.C_EK_model[i] = std::nextafter(m.C_EK_model[i], 2.0); });
  }
  differs("run_id", [](M& m) { ++m.run_id; });
  differs("n_trackers", [](M& m) { ++m.n_trackers; });
  differs("catalogue_count", [](M& m) { ++m.catalogue_count; });
  differs("harmonics", [](M& m) { --m.harmonics; });
  differs("recovery_gated_markers", [](M& m) { ++m.recovery_gated_markers; });
  differs("scenario", [](M& m) { m.scenario[0] = 'D'; });

  static calib_msg_MarkerCatalogue c{}, d{};
  const CatalogueEntry e[2] = {{101, Vec3(6371e3, 1.0, 2.0)}, {116, Vec3(3.0, 6371e3, 4.0)}};
  ASSERT_EQ(to_msg(e, 2, 9, c), Status::kOk);
  d = c;
  EXPECT_TRUE(same_content(c, d));
  d.entries[1].marker_id = 117;
  EXPECT_FALSE(same_content(c, d));
  for (int k = 0; k < 3; ++k) {
    d = c;
    d.entries[1].r_J[k] = std::nextafter(d.entries[1].r_J[k], 1e9);
    EXPECT_FALSE(same_content(c, d)) << k;
  }
  d = c;
  d.run_id = 10;
  EXPECT_FALSE(same_content(c, d));
  d = c;
  d.count = 1;
  EXPECT_FALSE(same_content(c, d));
}

TEST(ConfigTable, TaskConfigTakesEveryTravellingField) {
  const RunSetup s = distinct_setup();
  const TaskConfig c = task_config(s);
  EXPECT_EQ(bits(c.onboard.camera.focal_length_m), bits(s.camera.focal_length_m));
  EXPECT_EQ(bits(c.onboard.camera.half_width_x_m), bits(s.camera.half_width_x_m));
  EXPECT_EQ(bits(c.onboard.camera.half_width_y_m), bits(s.camera.half_width_y_m));
  EXPECT_TRUE(c.onboard.C_EK_model == s.C_EK_model);
  EXPECT_EQ(bits(c.eop.epoch_jd_utc), bits(s.eop.epoch_jd_utc));
  EXPECT_EQ(bits(c.eop.tai_minus_utc_s), bits(s.eop.tai_minus_utc_s));
  EXPECT_EQ(bits(c.eop.ut1_minus_utc_s), bits(s.eop.ut1_minus_utc_s));
  EXPECT_EQ(bits(c.eop.xp_rad), bits(s.eop.xp_rad));
  EXPECT_EQ(bits(c.eop.yp_rad), bits(s.eop.yp_rad));
  EXPECT_EQ(c.num_trackers, 3);
  // The nuisance model is the noise specification, field by field.
  const NuisanceModel& n = c.onboard.nuisance;
  EXPECT_TRUE(n.star_tracker_sigma_rad == s.noise.star_tracker_sigma_rad);
  EXPECT_EQ(bits(n.gps_sigma_m), bits(s.noise.gps_sigma_m));
  EXPECT_EQ(bits(n.catalogue_sigma_m), bits(s.noise.catalogue_sigma_m));
  EXPECT_EQ(bits(n.focal_rel_sigma), bits(s.noise.focal_rel_sigma));
  // The reading error is alpha: (h/sqrt 3 / f*)^2 (onboard_tuning.hpp reading_variance).
  const double a = s.noise.image_sigma_m / s.camera.focal_length_m;
  EXPECT_NEAR(c.onboard.observer.alpha, a * a, 1e-15 * a * a);
  EXPECT_EQ(bits(c.onboard.gate_nis), bits(s.onboard.gate_nis));
  EXPECT_TRUE(c.onboard.theta_random_walk == s.onboard.theta_random_walk);  // each axis its own
  EXPECT_TRUE(RunSetup{}.onboard.theta_random_walk.isZero());                 // the constant filter unless tuned
  const MotionModel& mm = c.onboard.motion;
  EXPECT_EQ(mm.harmonics, 2);
  EXPECT_EQ(bits(mm.period_s), bits(s.onboard.harmonic_period_s));
  EXPECT_EQ(bits(mm.harmonic_sigma_rad), bits(s.onboard.harmonic_sigma_rad));
  EXPECT_EQ(bits(mm.rate_sigma_rad_per_s), bits(s.onboard.theta_rate_sigma_rad_per_s));
  EXPECT_EQ(mm.t_ref_s, 0.0);  // the task's clock origin
  EXPECT_FALSE(task_config(RunSetup{}).onboard.motion.on());  // no motion states unless tuned
  // The flight default gate, when the sim sends it: a false alarm in 10^6 per marker.
  EXPECT_NEAR(RunSetup{}.onboard.gate_nis, 27.631021115928547, 1e-12);
  EXPECT_NEAR(std::exp(-RunSetup{}.onboard.gate_nis / 2.0), kFlightGateFalseAlarm, 1e-18);
  // The marker-pair check: its gate travels, its noise is the specification's.
  EXPECT_EQ(bits(c.pair_check.gate), bits(s.onboard.pair_gate));
  EXPECT_EQ(bits(c.pair_check.noise.image_sigma_m), bits(s.noise.image_sigma_m));
  EXPECT_EQ(bits(c.pair_check.noise.focal_rel_sigma), bits(s.noise.focal_rel_sigma));
  EXPECT_EQ(bits(c.pair_check.noise.gps_sigma_m), bits(s.noise.gps_sigma_m));
  EXPECT_EQ(bits(c.pair_check.noise.catalogue_sigma_m), bits(s.noise.catalogue_sigma_m));
  // Its flight default: chi-square 1 dof, a false alarm in 10^6 pairs (4.89 sigma).
  EXPECT_NEAR(RunSetup{}.onboard.pair_gate, 23.928, 1e-3);
  EXPECT_NEAR(std::erfc(std::sqrt(RunSetup{}.onboard.pair_gate / 2.0)), kFlightGateFalseAlarm, 1e-15);
  // The recovery's setting travels; its flight default is the task's.
  EXPECT_EQ(c.recovery.gated_markers, s.onboard.recovery_gated_markers);
  EXPECT_EQ(RunSetup{}.onboard.recovery_gated_markers, RecoveryConfig{}.gated_markers);
  // The flight defaults that do not travel.
  const TaskConfig d{};
  EXPECT_EQ(bits(c.max_wait_s), bits(d.max_wait_s));
  EXPECT_EQ(bits(c.max_lead_s), bits(d.max_lead_s));
  EXPECT_EQ(bits(c.interpolation.max_tracker_gap_s), bits(d.interpolation.max_tracker_gap_s));
  EXPECT_EQ(c.validate(), Status::kOk);
}

// ------------------------------------------------------------------ TaskHealth, estimate

TEST(HealthTable, EveryCounterReachesItsOwnWireField) {
  TaskHealth h;
  h.state = TaskState::kRunning;
  std::uint32_t v = 100;
  for (InputCounters* c : {&h.star_tracker, &h.gps, &h.centroid}) {
    c->received = ++v;
    c->accepted = ++v;
    c->rejected_total = ++v;
    for (int r = 0; r < kTaskRejectReasonCount; ++r) c->rejected[static_cast<std::size_t>(r)] = ++v;
  }
  h.centroids_applied = ++v;
  h.centroids_pending = ++v;
  h.marker_pairs_checked = ++v;
  for (int s = 0; s < kStatusCount; ++s) h.core_rejected[static_cast<std::size_t>(s)] = ++v;
  h.core_unconverged = ++v;
  h.ticks = ++v;
  h.ticks_rejected = ++v;
  h.last_tick_s = 1234.25;
  for (int k = 0; k < kMaxTrackers; ++k) h.tracker_buffer_fill[static_cast<std::size_t>(k)] = static_cast<int>(++v);
  h.gps_buffer_fill = static_cast<int>(++v);
  h.catalogue_size = static_cast<int>(++v);
  h.gated_runs = ++v;
  h.recoveries = ++v;
  h.recovery_readmitted = ++v;
  h.recovery_log_overflow = ++v;
  h.recovery_abandoned = ++v;
  LinkHealth l;
  l.run_id = ++v;
  l.seq = ++v;
  l.state = LinkState::kStalled;
  l.end_of_run = true;
  l.last_tick_seq = ++v;
  l.seconds_since_tick = 0.75;
  l.estimate_sequence = ++v;
  l.ticks_incomplete = ++v;
  for (int r = 0; r < kLinkRejectReasonCount; ++r) l.rejected[r] = ++v;
  l.input_writers_matched = ++v;
  l.estimate_readers = ++v;

  calib_msg_TaskHealth m{};
  to_msg(h, l, m);
  EXPECT_EQ(m.task_state, static_cast<std::uint8_t>(TaskState::kRunning));
  EXPECT_EQ(m.link_state, static_cast<std::uint8_t>(LinkState::kStalled));
  EXPECT_TRUE(m.end_of_run);
  EXPECT_EQ(m.run_id, l.run_id);
  EXPECT_EQ(m.seq, l.seq);
  EXPECT_EQ(m.last_tick_seq, l.last_tick_seq);
  EXPECT_EQ(bits(m.last_tick_t), bits(h.last_tick_s));
  EXPECT_EQ(bits(m.seconds_since_tick), bits(l.seconds_since_tick));
  EXPECT_EQ(m.estimate_sequence, l.estimate_sequence);
  EXPECT_EQ(m.ticks, h.ticks);
  EXPECT_EQ(m.ticks_rejected, h.ticks_rejected);
  EXPECT_EQ(m.ticks_incomplete, l.ticks_incomplete);
  const InputCounters* in[] = {&h.star_tracker, &h.gps, &h.centroid};
  const calib_msg_InputHealth* out[] = {&m.star_tracker, &m.gps, &m.centroid};
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(out[k]->received, in[k]->received) << k;
    EXPECT_EQ(out[k]->accepted, in[k]->accepted) << k;
    EXPECT_EQ(out[k]->rejected_total, in[k]->rejected_total) << k;
    for (int r = 0; r < calib_msg_MAX_TASK_REASONS; ++r) {
      EXPECT_EQ(out[k]->rejected[r], r < kTaskRejectReasonCount ? in[k]->rejected[static_cast<std::size_t>(r)] : 0u)
          << k << " reason " << r;
    }
  }
  EXPECT_EQ(m.task_reason_count, static_cast<std::uint32_t>(kTaskRejectReasonCount));
  EXPECT_EQ(m.centroids_applied, h.centroids_applied);
  EXPECT_EQ(m.centroids_pending, h.centroids_pending);
  EXPECT_EQ(m.marker_pairs_checked, h.marker_pairs_checked);
  for (int s = 0; s < calib_msg_MAX_CORE_STATUS; ++s) {
    EXPECT_EQ(m.core_rejected[s], s < kStatusCount ? h.core_rejected[static_cast<std::size_t>(s)] : 0u) << s;
  }
  EXPECT_EQ(m.core_status_count, static_cast<std::uint32_t>(kStatusCount));
  EXPECT_EQ(m.core_unconverged, h.core_unconverged);
  for (int k = 0; k < calib_msg_MAX_TRACKERS; ++k) {
    EXPECT_EQ(m.tracker_buffer_fill[k], k < kMaxTrackers ? h.tracker_buffer_fill[static_cast<std::size_t>(k)] : 0)
        << k;
  }
  EXPECT_EQ(m.gps_buffer_fill, h.gps_buffer_fill);
  EXPECT_EQ(m.catalogue_size, h.catalogue_size);
  for (int r = 0; r < calib_msg_MAX_LINK_REASONS; ++r) {
    EXPECT_EQ(m.link_rejected[r], r < kLinkRejectReasonCount ? l.rejected[r] : 0u) << r;
  }
  EXPECT_EQ(m.link_reason_count, static_cast<std::uint32_t>(kLinkRejectReasonCount));
  EXPECT_EQ(m.input_writers_matched, l.input_writers_matched);
  EXPECT_EQ(m.estimate_readers, l.estimate_readers);
  EXPECT_EQ(m.gated_runs, h.gated_runs);
  EXPECT_EQ(m.recoveries, h.recoveries);
  EXPECT_EQ(m.recovery_readmitted, h.recovery_readmitted);
  EXPECT_EQ(m.recovery_log_overflow, h.recovery_log_overflow);
  EXPECT_EQ(m.recovery_abandoned, h.recovery_abandoned);
}

TEST(EstimateTable, EveryFieldRoundTrips) {
  CalibrationEstimate e;
  e.t_s = 101.5;
  e.tick_s = 101.75;
  e.theta_hat = Vec3(1.1e-3, -2.2e-4, 3.3e-5);
  e.C_EK = rot_exp(Vec3(0.1, -0.2, 0.3));
  for (int i = 0; i < 9; ++i) e.P(i / 3, i % 3) = 1e-10 * (i + 1);  // not symmetric: a transpose shows
  e.accepted = 11;
  e.rejected = 12;
  e.markers_processed = 23;
  e.sequence = 7;
  calib_msg_CalibrationEstimate m{};
  to_msg(e, 5, 9, m);
  EXPECT_EQ(m.run_id, 5u);
  EXPECT_EQ(m.tick_seq, 9u);
  EXPECT_EQ(m.seq, 7u);
  for (int i = 0; i < 9; ++i) {
    EXPECT_EQ(bits(m.C_EK[i]), bits(e.C_EK(i / 3, i % 3))) << i;
    EXPECT_EQ(bits(m.P[i]), bits(e.P(i / 3, i % 3))) << i;
  }
  const CalibrationEstimate b = from_msg(m);
  EXPECT_EQ(bits(b.t_s), bits(e.t_s));
  EXPECT_EQ(bits(b.tick_s), bits(e.tick_s));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(bits(b.theta_hat(i)), bits(e.theta_hat(i)));
  EXPECT_TRUE(b.C_EK == e.C_EK);
  EXPECT_TRUE(b.P == e.P);
  EXPECT_EQ(b.accepted, 11u);
  EXPECT_EQ(b.rejected, 12u);
  EXPECT_EQ(b.markers_processed, 23u);
  EXPECT_EQ(b.sequence, 7u);
}

}  // namespace
}  // namespace calib::dds
