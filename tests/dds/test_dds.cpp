// Unit tests of the DDS adapter (fsw/dds): conversions bit for bit, the QoS
// table as Cyclone sees it, transient-local late joiners, the RAII entities.
// In-process (two participants of one domain); the repository's loopback
// config, a domain per test and a discovery tag per test process.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cstring>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>
#include <unistd.h>

#include "calib/core/rotations.hpp"
#include "calib/dds/convert.hpp"
#include "calib/dds/entities.hpp"
#include "calib/dds/environment.hpp"
#include "calib/dds/inputs.hpp"
#include "calib/dds/node.hpp"
#include "calib/dds/protocol.hpp"
#include "calib/dds/qos.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/dds/sil_run.hpp"

namespace calib::dds {
namespace {

std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }

class DdsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string tag = "dds-" + std::to_string(getpid());
    setenv("CALIB_DDS_TAG", tag.c_str(), 1);
    ensure_cyclone_config();
  }
};

TEST(Convert, SensorsRoundTripBitForBit) {
  StarTrackerSample s;
  s.t_s = 1234.5678901234567;
  s.q_IE = Quat(0.1, -0.7, 0.3, std::sqrt(1.0 - 0.01 - 0.49 - 0.09));
  s.tracker_id = 3;
  calib_msg_StarTrackerAttitude ms{};
  to_msg(s, 7, 9, ms);
  EXPECT_EQ(ms.run_id, 7u);
  EXPECT_EQ(ms.seq, 9u);
  EXPECT_EQ(ms.q[0], s.q_IE.w());  // scalar first on the wire
  const StarTrackerSample s2 = from_msg(ms);
  EXPECT_EQ(bits(s2.t_s), bits(s.t_s));
  for (int i = 0; i < 4; ++i) EXPECT_EQ(bits(s2.q_IE.coeffs()(i)), bits(s.q_IE.coeffs()(i)));
  EXPECT_EQ(s2.tracker_id, 3);

  GpsFix g;
  g.t_s = 0.1;
  g.R_J = Vec3(7e6 / 3.0, -1.1e6, 2.2e-3);
  g.V_J = Vec3(1.0 / 7.0, 7500.25, -3.0);
  calib_msg_GpsFix mg{};
  to_msg(g, 1, 2, mg);
  const GpsFix g2 = from_msg(mg);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(bits(g2.R_J(i)), bits(g.R_J(i)));
    EXPECT_EQ(bits(g2.V_J(i)), bits(g.V_J(i)));
  }

  MarkerCentroid c{4711, 116, 99.5, 1.0 / 3.0 * 1e-2, -2.0 / 7.0 * 1e-2};
  calib_msg_MarkerCentroid mc{};
  to_msg(c, mc);
  const MarkerCentroid c2 = from_msg(mc);
  EXPECT_EQ(c2.image_id, 4711u);
  EXPECT_EQ(c2.marker_id, 116u);
  EXPECT_EQ(bits(c2.t_exposure_s), bits(c.t_exposure_s));
  EXPECT_EQ(bits(c2.x_m), bits(c.x_m));
  EXPECT_EQ(bits(c2.y_m), bits(c.y_m));
}

// A tick's centroids leave as batches of MAX_BATCH_CENTROIDS, full but the
// tick's last, seq counting batches; the other inputs one message a sample.
// Unpacked, the task gets the same samples in the same order.
TEST(Convert, WirePackerBatchesATicksCentroidsAndUnpacksThemInOrder) {
  constexpr int kBatch = calib_msg_MAX_BATCH_CENTROIDS;
  const int per_tick[] = {kBatch + 3, 0, 1, kBatch};
  WirePacker packer;
  packer.start(77);
  std::vector<MarkerCentroid> sent, got;
  std::vector<std::uint32_t> counts, seqs;
  std::uint32_t next_id = 1;
  for (const int n : per_tick) {
    std::vector<MarkerCentroid> tick;
    for (int i = 0; i < n; ++i, ++next_id) {
      tick.push_back({next_id, 1000 + next_id, 0.5 * next_id, 1e-3 / next_id, -2e-3 / next_id});
    }
    GpsFix g;
    g.t_s = next_id;
    packer.tick(
        [&](auto&& sink) {
          sink(g);
          for (const MarkerCentroid& c : tick) sink(c);
        },
        [&]<class S>(std::type_identity<S>, const MsgOf<S>& m) {
          EXPECT_EQ(m.run_id, 77u);
          if constexpr (std::is_same_v<S, MarkerCentroid>) {
            counts.push_back(m.count);
            seqs.push_back(m.seq);
            for_each_sample(m, [&](const MarkerCentroid& c) { got.push_back(c); });
          }
        });
    sent.insert(sent.end(), tick.begin(), tick.end());
  }
  EXPECT_EQ(counts, (std::vector<std::uint32_t>{kBatch, 3, 1, kBatch}));
  EXPECT_EQ(seqs, (std::vector<std::uint32_t>{1, 2, 3, 4}));
  EXPECT_EQ(packer.messages<MarkerCentroid>(), 4u);
  EXPECT_EQ(packer.messages<GpsFix>(), 4u);
  calib_msg_SimTick t{};
  packer.announce(t);
  EXPECT_EQ(t.n_centroid_batch, 4u);
  EXPECT_EQ(t.n_gps, 4u);
  EXPECT_EQ(t.n_star_tracker, 0u);
  ASSERT_EQ(got.size(), sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(got[i].image_id, sent[i].image_id);
    EXPECT_EQ(got[i].marker_id, sent[i].marker_id);
    EXPECT_EQ(bits(got[i].x_m), bits(sent[i].x_m));
  }
}

// A batch count no sim sends carries nothing (calib-task counts it malformed_batch).
TEST(Convert, BatchWithACountOutOfRangeCarriesNoCentroid) {
  calib_msg_CentroidBatch b{};
  for (const std::uint32_t n : {0u, std::uint32_t{calib_msg_MAX_BATCH_CENTROIDS} + 1, 0xFFFFFFFFu}) {
    b.count = n;
    int calls = 0;
    for_each_sample(b, [&](const MarkerCentroid&) { ++calls; });
    EXPECT_EQ(samples_in(b), 0) << n;
    EXPECT_EQ(calls, 0) << n;
  }
  b.count = calib_msg_MAX_BATCH_CENTROIDS;
  EXPECT_EQ(samples_in(b), calib_msg_MAX_BATCH_CENTROIDS);
}

// calib-sim refuses a run whose tick would carry more centroids than calib-task
// stages (8 batches of 32), and takes one at exactly that many.
TEST(SilRun, CapacityCheckCountsCentroidsAgainstTheStagedBatches) {
  sil::SilRun run = sil::make_sil_run(sil::SilOptions{});
  ASSERT_EQ(sil::check_capacities(run), "");
  constexpr int kCapacity = InputWire<MarkerCentroid>::staging * calib_msg_MAX_BATCH_CENTROIDS;
  static_assert(kCapacity == 256);
  const std::size_t load = sil::max_tick_load(run.v, run.ticks)[kInputIndex<MarkerCentroid>];
  ASSERT_LT(load, static_cast<std::size_t>(kCapacity));
  // Copies of the first centroid raise the load of its tick to exactly the capacity ...
  const MarkerCentroid first = run.v.centroids.front();
  run.v.centroids.insert(run.v.centroids.begin(), kCapacity - load, first);
  ASSERT_EQ(sil::max_tick_load(run.v, run.ticks)[kInputIndex<MarkerCentroid>], static_cast<std::size_t>(kCapacity));
  EXPECT_EQ(sil::check_capacities(run), "");
  // ... and one more is refused, with the numbers.
  run.v.centroids.insert(run.v.centroids.begin(), first);
  EXPECT_EQ(sil::check_capacities(run), "centroid: 257 samples at one tick, calib-task stages 256; ");
}

// A data set's [onboard] values pass the reader's checks but may be outside
// what calib-task accepts on the wire: calib-sim names the field before it plays.
TEST(SilRun, ConfigurationTheTaskWouldRefuseIsNamed) {
  sil::SilRun run = sil::make_sil_run(sil::SilOptions{});
  run.setup.onboard.harmonics = 2;
  run.setup.onboard.harmonic_sigma_rad = 1e-5;
  run.setup.onboard.harmonic_period_s = kMinHarmonicPeriodS;
  EXPECT_EQ(sil::check_capacities(run), "");
  run.setup.onboard.harmonic_period_s = std::nextafter(kMinHarmonicPeriodS, 0.0);
  EXPECT_EQ(sil::check_capacities(run),
            "config: harmonic_period outside what calib-task accepts (docs/dds.md \"Rogue writers\"); ");
}

TEST(Convert, EstimateRoundTripRowMajor) {
  CalibrationEstimate e;
  e.t_s = 3.5;
  e.tick_s = 3.75;
  e.theta_hat = Vec3(1e-3, -2e-4, 3e-5);
  e.C_EK = rot_exp(Vec3(0.1, 0.2, 0.3));
  e.P << 1, 2, 3, 4, 5, 6, 7, 8, 9;
  e.accepted = 5;
  e.rejected = 1;
  e.markers_processed = 6;
  e.sequence = 4;
  calib_msg_CalibrationEstimate m{};
  to_msg(e, 11, 12, m);
  EXPECT_EQ(m.P[1], 2.0);  // row-major: P(0, 1)
  EXPECT_EQ(m.P[3], 4.0);  // P(1, 0)
  EXPECT_EQ(m.tick_seq, 12u);
  const CalibrationEstimate e2 = from_msg(m);
  EXPECT_EQ(e2.sequence, 4u);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(bits(e2.C_EK(i / 3, i % 3)), bits(e.C_EK(i / 3, i % 3)));
  EXPECT_TRUE(e2.P == e.P);
}

// calib-task builds its TaskConfig from calib_config; it must be the one the
// ground tool builds in-process for the same variant, field by field.
TEST(Convert, ConfigTopicGivesTheGroundToolsTaskConfig) {
  const sil::SilRun run = sil::make_sil_run(sil::SilOptions{});
  calib_msg_CalibrationConfig m{};
  to_msg(run.setup, 42, run.cfg.name.c_str(), m);
  RunSetup back;
  ASSERT_EQ(from_msg(m, back), Status::kOk);
  const TaskConfig got = task_config(back);
  const TaskConfig want = ground::task_config_for(
      run.v, make_onboard_config(sim::sensor_noise(run.cfg), run.v.camera_model, run.v.C_EK_model),
      sim::sensor_noise(run.cfg));
  EXPECT_EQ(bits(got.onboard.camera.focal_length_m), bits(want.onboard.camera.focal_length_m));
  EXPECT_TRUE(got.onboard.C_EK_model == want.onboard.C_EK_model);
  EXPECT_TRUE(got.onboard.P0 == want.onboard.P0);
  EXPECT_EQ(bits(got.onboard.observer.alpha), bits(want.onboard.observer.alpha));
  EXPECT_EQ(bits(got.onboard.observer.beta), bits(want.onboard.observer.beta));
  EXPECT_EQ(got.onboard.max_iterations, want.onboard.max_iterations);
  EXPECT_EQ(bits(got.eop.epoch_jd_utc), bits(want.eop.epoch_jd_utc));
  EXPECT_EQ(got.num_trackers, want.num_trackers);
  EXPECT_EQ(bits(got.max_wait_s), bits(want.max_wait_s));
  EXPECT_EQ(bits(got.pair_check.gate), bits(want.pair_check.gate));
  EXPECT_EQ(bits(got.pair_check.noise.image_sigma_m), bits(want.pair_check.noise.image_sigma_m));
  EXPECT_EQ(bits(got.pair_check.noise.focal_rel_sigma), bits(want.pair_check.noise.focal_rel_sigma));
  EXPECT_EQ(bits(got.pair_check.noise.gps_sigma_m), bits(want.pair_check.noise.gps_sigma_m));
  EXPECT_EQ(bits(got.pair_check.noise.catalogue_sigma_m), bits(want.pair_check.noise.catalogue_sigma_m));
  EXPECT_GT(got.pair_check.noise.focal_rel_sigma, 0.0);  // the specification's, not the zero default
  EXPECT_STREQ(m.scenario, run.cfg.name.c_str());
}

TEST(Convert, BadConfigAndCatalogueAreRejected) {
  RunSetup s;
  calib_msg_CalibrationConfig m{};
  to_msg(s, 1, nullptr, m);
  RunSetup out;
  EXPECT_EQ(from_msg(m, out), Status::kOk);
  m.n_trackers = 0;
  EXPECT_EQ(from_msg(m, out), Status::kBadParameter);
  m.n_trackers = kMaxTrackers + 1;
  EXPECT_EQ(from_msg(m, out), Status::kBadParameter);
  m.n_trackers = 1;
  m.C_EK_model[4] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(from_msg(m, out), Status::kNonFinite);

  static calib_msg_MarkerCatalogue cat{};
  CatalogueEntry e[2] = {{101, Vec3(6371e3, 2, 3)}, {116, Vec3(4, 6371e3, 6)}};
  EXPECT_EQ(to_msg(e, 2, 5, cat), Status::kOk);
  CatalogueEntry back[2];
  EXPECT_EQ(from_msg(cat, back, 2), 2);
  EXPECT_EQ(back[1].marker_id, 116u);
  EXPECT_EQ(from_msg(cat, back, 1), -1);  // more than the capacity
  EXPECT_EQ(to_msg(e, calib_msg_MAX_CATALOGUE + 1, 5, cat), Status::kBadParameter);
  cat.count = calib_msg_MAX_CATALOGUE + 1;
  EXPECT_EQ(from_msg(cat, back, 2), -1);
}

TEST(Convert, HealthCarriesEveryCounter) {
  TaskHealth h;
  h.centroid.received = 10;
  h.centroid.rejected[static_cast<int>(TaskRejectReason::kUnknownMarker)] = 7;
  h.core_rejected[static_cast<int>(Status::kSingularGeometry)] = 2;
  LinkHealth l;
  l.state = LinkState::kStalled;
  l.rejected[static_cast<int>(LinkRejectReason::kForeignRun)] = 3;
  calib_msg_TaskHealth m{};
  to_msg(h, l, m);
  EXPECT_EQ(m.centroid.received, 10u);
  EXPECT_EQ(m.centroid.rejected[static_cast<int>(TaskRejectReason::kUnknownMarker)], 7u);
  EXPECT_EQ(m.core_rejected[static_cast<int>(Status::kSingularGeometry)], 2u);
  EXPECT_EQ(m.link_rejected[static_cast<int>(LinkRejectReason::kForeignRun)], 3u);
  EXPECT_EQ(m.link_state, static_cast<std::uint8_t>(LinkState::kStalled));
  EXPECT_EQ(m.task_reason_count, static_cast<std::uint32_t>(kTaskRejectReasonCount));
  EXPECT_EQ(m.link_reason_count, static_cast<std::uint32_t>(kLinkRejectReasonCount));
}

// The QoS Cyclone applied to the entities is the table of qos.cpp.
TEST_F(DdsTest, EntitiesCarryTheQosTable) {
  Participant p(161);
  ASSERT_TRUE(p.ok()) << dds_strretcode(p.error());
  const Topic te = Topic::of<calib_msg_CalibrationEstimate>(p);
  const Topic tc = Topic::of<calib_msg_CentroidBatch>(p);
  const Writer<calib_msg_CalibrationEstimate> we(p, te);
  const Reader<calib_msg_CalibrationEstimate> re(p, te);
  const Writer<calib_msg_CentroidBatch> wc(p, tc);
  ASSERT_TRUE(we.ok() && re.ok() && wc.ok());

  Qos q;
  ASSERT_EQ(dds_get_qos(we.get(), q.get()), DDS_RETCODE_OK);
  dds_durability_kind_t dk{};
  ASSERT_TRUE(dds_qget_durability(q.get(), &dk));
  EXPECT_EQ(dk, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_duration_t cleanup{};
  dds_history_kind_t hk{};
  int32_t depth = 0, ms = 0, mi = 0, mspi = 0;
  ASSERT_TRUE(dds_qget_durability_service(q.get(), &cleanup, &hk, &depth, &ms, &mi, &mspi));
  EXPECT_EQ(hk, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(depth, 1);
  ASSERT_TRUE(dds_qget_history(q.get(), &hk, &depth));
  EXPECT_EQ(hk, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(depth, 32);
  dds_reliability_kind_t rk{};
  dds_duration_t blocking{};
  ASSERT_TRUE(dds_qget_reliability(q.get(), &rk, &blocking));
  EXPECT_EQ(rk, DDS_RELIABILITY_RELIABLE);

  ASSERT_EQ(dds_get_qos(re.get(), q.get()), DDS_RETCODE_OK);
  ASSERT_TRUE(dds_qget_history(q.get(), &hk, &depth));
  EXPECT_EQ(hk, DDS_HISTORY_KEEP_ALL);

  ASSERT_EQ(dds_get_qos(wc.get(), q.get()), DDS_RETCODE_OK);
  ASSERT_TRUE(dds_qget_history(q.get(), &hk, &depth));
  EXPECT_EQ(hk, DDS_HISTORY_KEEP_ALL);
  ASSERT_TRUE(dds_qget_durability(q.get(), &dk));
  EXPECT_EQ(dk, DDS_DURABILITY_VOLATILE);
}

// A reader created after 5 estimates were written gets the latest one only.
TEST_F(DdsTest, LateJoinerGetsLatestEstimateOnly) {
  Participant pw(162);
  ASSERT_TRUE(pw.ok());
  const Topic tw = Topic::of<calib_msg_CalibrationEstimate>(pw);
  const Writer<calib_msg_CalibrationEstimate> w(pw, tw);
  ASSERT_TRUE(w.ok());
  for (std::uint32_t k = 1; k <= 5; ++k) {
    calib_msg_CalibrationEstimate m{};
    m.run_id = 1;
    m.seq = k;
    ASSERT_EQ(w.write(m), DDS_RETCODE_OK);
  }
  Participant pr(162);
  ASSERT_TRUE(pr.ok());
  const Topic tr = Topic::of<calib_msg_CalibrationEstimate>(pr);
  const Reader<calib_msg_CalibrationEstimate> r(pr, tr);
  ASSERT_TRUE(r.ok());
  TakeBuffer<calib_msg_CalibrationEstimate, 8> buf;
  std::vector<std::uint32_t> got;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (got.empty() && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const dds_return_t n = buf.take(r);
    for (int i = 0; i < n; ++i)
      if (buf.valid(i)) got.push_back(buf[i].seq);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // nothing else may follow
  const dds_return_t n = buf.take(r);
  for (int i = 0; i < n; ++i)
    if (buf.valid(i)) got.push_back(buf[i].seq);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], 5u);
}

// Keep-all sensor topics lose nothing and keep the writer's order.
TEST_F(DdsTest, SensorTopicDeliversEverySampleInOrder) {
  Participant p(163);
  ASSERT_TRUE(p.ok());
  const Topic t = Topic::of<calib_msg_CentroidBatch>(p);
  const Reader<calib_msg_CentroidBatch> r(p, t);
  const Writer<calib_msg_CentroidBatch> w(p, t);
  ASSERT_TRUE(r.ok() && w.ok());
  const std::uint32_t kN = 2000;
  for (std::uint32_t k = 1; k <= kN; ++k) {
    calib_msg_CentroidBatch m{};
    m.run_id = 1;
    m.seq = k;
    ASSERT_EQ(w.write(m), DDS_RETCODE_OK);
  }
  TakeBuffer<calib_msg_CentroidBatch, 64> buf;
  std::uint32_t next = 1;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (next <= kN && std::chrono::steady_clock::now() < end) {
    const dds_return_t n = buf.take(r);
    if (n == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    for (int i = 0; i < n; ++i) {
      if (!buf.valid(i)) continue;
      ASSERT_EQ(buf[i].seq, next);
      ++next;
    }
  }
  EXPECT_EQ(next, kN + 1);
}

TEST_F(DdsTest, EntityRaiiAndErrorsAsValues) {
  Participant p(164);
  ASSERT_TRUE(p.ok());
  Topic t = Topic::of<calib_msg_SimTick>(p);
  ASSERT_TRUE(t.ok());
  Topic moved = std::move(t);
  EXPECT_FALSE(t.ok());
  EXPECT_TRUE(moved.ok());
  const Writer<calib_msg_SimTick> bad(p, t);  // from a moved-from (null) topic
  EXPECT_FALSE(bad.ok());
  EXPECT_LT(bad.error(), 0);
  GuardCondition g(p);
  WaitSet ws(p);
  ASSERT_TRUE(g.ok() && ws.ok());
  ASSERT_EQ(ws.attach(g, 1), DDS_RETCODE_OK);
  EXPECT_EQ(ws.wait(DDS_MSECS(10)), 0);
  ASSERT_EQ(g.set(true), DDS_RETCODE_OK);
  dds_attach_t tag = 0;
  EXPECT_EQ(ws.wait(&tag, 1, DDS_SECS(1)), 1);
  EXPECT_EQ(tag, 1);
  EXPECT_TRUE(g.triggered());
}

// One drain takes at most kMaxTakeRounds buffers full, in order; the rest
// stays for the next drain.
TEST_F(DdsTest, NodeDrainIsBoundedAndKeepsOrder) {
  NodeCore node;
  ASSERT_EQ(node.create(166), DDS_RETCODE_OK);
  ReaderPort<calib_msg_CentroidBatch, 4> in;
  WriterPort<calib_msg_CentroidBatch> out;
  ASSERT_EQ(create_ports(node.participant(), in, out), DDS_RETCODE_OK);
  ASSERT_EQ(node.attach({&in.data}), DDS_RETCODE_OK);
  const std::uint32_t kBound = kMaxTakeRounds * 4;
  const std::uint32_t kN = kBound + 10;
  for (std::uint32_t k = 1; k <= kN; ++k) {
    calib_msg_CentroidBatch m{};
    m.seq = k;
    ASSERT_EQ(out.write(m), DDS_RETCODE_OK);
  }
  std::uint32_t next = 1;
  std::uint32_t largest = 0;
  const double end = wall_now() + 10.0;
  while (next <= kN && wall_now() < end) {
    std::uint32_t taken = 0;
    ASSERT_EQ(in.drain([&](const calib_msg_CentroidBatch& m) {
      EXPECT_EQ(m.seq, next);
      ++next;
      ++taken;
    }),
              DDS_RETCODE_OK);
    EXPECT_LE(taken, kBound);
    largest = std::max(largest, taken);
    if (taken == 0) (void)node.waitset().wait(DDS_MSECS(10));
  }
  EXPECT_EQ(next, kN + 1);
  EXPECT_EQ(largest, kBound) << "local delivery is synchronous: the first drain meets the bound";
}

// A port on no participant reports the creation error; so does the node's first failed entity.
TEST(Node, CreationErrorsAreValues) {
  const Participant none;
  ReaderPort<calib_msg_SimTick, 2> in;
  WriterPort<calib_msg_SimTick> out;
  EXPECT_LT(in.create(none), 0);
  EXPECT_LT(out.create(none), 0);
  EXPECT_LT(create_ports(none, out, in), 0);
  EXPECT_LT(first_error({&in.topic, &in.reader}), 0);
  EXPECT_EQ(first_error({}), DDS_RETCODE_OK);
}

TEST(Environment, RepositoryConfigIsLoopbackOnly) {
  const std::string path = repo_cyclone_config_path();
  std::FILE* f = std::fopen(path.c_str(), "r");
  ASSERT_NE(f, nullptr) << path;
  std::string text;
  char buf[4096];
  size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
  std::fclose(f);
  EXPECT_NE(text.find("<NetworkInterface name=\"lo\"/>"), std::string::npos);
  EXPECT_NE(text.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
  EXPECT_NE(text.find("<Peer Address=\"127.0.0.1\"/>"), std::string::npos);
  EXPECT_NE(text.find("<ParticipantIndex>auto</ParticipantIndex>"), std::string::npos);
  EXPECT_NE(text.find("<Enable>false</Enable>"), std::string::npos);
}

}  // namespace
}  // namespace calib::dds
