// Rogue writers and every link rejection reason (docs/dds.md "Rogue writers",
// docs/testing.md): calib-task's node runs in a thread of this process; the
// test's writers are other participants of the same domain (the repository's
// loopback config, a discovery tag per process). Local delivery is
// synchronous, so a sample is in the node's reader when write() returns; the
// counts are read back from the node's health topic, every reason at once, and
// must stay what the rule gives (no extra count) for several health periods.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <unistd.h>

#include "calib/app/task_node.hpp"
#include "calib/core/rotations.hpp"
#include "calib/dds/environment.hpp"
#include "calib/dds/node.hpp"
#include "calib/ground/dds/monitor.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/sim/dds/lockstep_player.hpp"
#include "calib/sim/dds/sil_run.hpp"
#include "calib/sim/sensor_noise.hpp"

namespace calib {
namespace {

using dds::LinkRejectReason;
using Counts = std::array<std::uint32_t, dds::kLinkRejectReasonCount>;

constexpr int kLinkDomain = 191;
constexpr int kRogueRunDomain = 192;
constexpr int kMonitorDomain = 193;
constexpr double kWaitS = 10.0;  // bound of every wait
constexpr std::uint32_t kTicks = dds::kStageTicks;
constexpr std::uint32_t kGpsStaging = dds::InputWire<GpsFix>::staging;
constexpr std::uint32_t kCentroidStaging = dds::InputWire<MarkerCentroid>::staging;

std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }

void set_up_environment() {
  const std::string tag = "rogue-" + std::to_string(getpid());
  setenv("CALIB_DDS_TAG", tag.c_str(), 1);
  dds::ensure_cyclone_config();
}

// The Table 3 run (variant 0): its configuration is the one every test uses.
const sil::SilRun& table3() {
  static const sil::SilRun run = sil::make_sil_run(sil::SilOptions{});
  return run;
}

void config_msg(std::uint32_t run_id, calib_msg_CalibrationConfig& m) {
  dds::to_msg(table3().setup, run_id, "table3", m);
}

void catalogue_msg(std::uint32_t run_id, calib_msg_MarkerCatalogue& m) {
  const auto& cat = table3().v.catalogue;
  ASSERT_EQ(dds::to_msg(cat.data(), static_cast<int>(cat.size()), run_id, m), Status::kOk);
}

Counts counts(std::initializer_list<std::pair<LinkRejectReason, std::uint32_t>> l) {
  Counts c{};
  for (const auto& [r, n] : l) c[static_cast<std::size_t>(r)] = n;
  return c;
}

std::string show(const Counts& c) {
  std::string s;
  for (int r = 1; r < dds::kLinkRejectReasonCount; ++r) {
    if (c[static_cast<std::size_t>(r)] == 0) continue;
    s += std::string(dds::to_string(static_cast<LinkRejectReason>(r))) + " " +
         std::to_string(c[static_cast<std::size_t>(r)]) + ", ";
  }
  return s.empty() ? "none" : s;
}

template <class Writer>
bool wait_matched(const Writer& w, int n = 1) {
  const double end = dds::wall_now() + kWaitS;
  while (w.matched() < n) {
    if (dds::wall_now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

// calib-task's node in a thread; stopped by its guard condition.
class NodeThread {
 public:
  explicit NodeThread(int domain) {
    app::TaskNodeOptions opt;
    opt.domain = domain;
    opt.idle_timeout_s = 0.0;   // never: the test stops it
    opt.stall_s = 600.0;        // no state change while the test pauses
    opt.sample_wait_s = 600.0;  // a tick waits for its samples
    opt.health_period_s = 0.05;
    node_ = std::make_unique<app::TaskNode>();
    ok_ = node_->init(opt);
    if (ok_) thread_ = std::thread([this] { why_ = node_->run(no_signals_); });
  }
  ~NodeThread() { stop(); }
  NodeThread(const NodeThread&) = delete;
  NodeThread& operator=(const NodeThread&) = delete;

  [[nodiscard]] bool ok() const { return ok_; }
  void stop() {
    if (!thread_.joinable()) return;
    (void)dds_set_guardcondition(node_->guard(), true);
    thread_.join();
  }
  // After the thread ended by itself.
  app::ExitReason join() {
    if (thread_.joinable()) thread_.join();
    return why_;
  }
  [[nodiscard]] const app::TaskNode& node() const { return *node_; }

 private:
  std::unique_ptr<app::TaskNode> node_;
  dds::SignalWatcher no_signals_;  // never started
  std::thread thread_;
  app::ExitReason why_{app::ExitReason::kError};
  bool ok_{false};
};

// A participant that writes what the sim writes (the task's inputs).
struct SimSide {
  dds::Participant p;
  dds::WriterPort<calib_msg_CalibrationConfig> cfg;
  dds::WriterPort<calib_msg_MarkerCatalogue> cat;
  dds::WriterPort<calib_msg_SimTick> tick;
  dds::WriterPort<calib_msg_StarTrackerAttitude> st;
  dds::WriterPort<calib_msg_GpsFix> gps;
  dds::WriterPort<calib_msg_CentroidBatch> cen;

  explicit SimSide(int domain) : p(domain) {
    EXPECT_EQ(dds::create_ports(p, cfg, cat, tick, st, gps, cen), DDS_RETCODE_OK);
    for (const bool m : {wait_matched(cfg.writer), wait_matched(cat.writer), wait_matched(tick.writer),
                         wait_matched(st.writer), wait_matched(gps.writer), wait_matched(cen.writer)}) {
      EXPECT_TRUE(m) << "the node's readers did not match";
    }
  }
  void configure(std::uint32_t run) {
    static calib_msg_CalibrationConfig c{};
    static calib_msg_MarkerCatalogue k{};
    config_msg(run, c);
    catalogue_msg(run, k);
    ASSERT_EQ(cat.write(k), DDS_RETCODE_OK);
    ASSERT_EQ(cfg.write(c), DDS_RETCODE_OK);
  }
  // A batch of `count` centroids (the count as written, in range or not).
  void centroid(std::uint32_t run, std::uint32_t seq, std::uint32_t count = 1) const {
    static calib_msg_CentroidBatch m{};
    m = calib_msg_CentroidBatch{};
    m.run_id = run;
    m.seq = seq;
    m.count = count;
    m.centroids[0].image_id = 1;
    m.centroids[0].marker_id = 1;
    m.centroids[0].t_exposure = 1.0;
    EXPECT_EQ(cen.write(m), DDS_RETCODE_OK);
  }
  void gps_fix(std::uint32_t run, std::uint32_t seq) const {
    calib_msg_GpsFix m{};
    m.run_id = run;
    m.seq = seq;
    m.t = 0.5 * seq;
    m.R_J[0] = 7.0e6;
    m.V_J[1] = 7.5e3;
    EXPECT_EQ(gps.write(m), DDS_RETCODE_OK);
  }
  void sim_tick(std::uint32_t run, std::uint32_t seq, std::uint32_t n_gps, std::uint32_t n_centroid_batch = 0,
                bool last = false) const {
    calib_msg_SimTick t{};
    t.run_id = run;
    t.seq = seq;
    t.t = 0.25 * seq;
    t.n_gps = n_gps;
    t.n_centroid_batch = n_centroid_batch;
    t.last = last;
    EXPECT_EQ(tick.write(t), DDS_RETCODE_OK);
  }
};

// The node's health as a monitor sees it.
class HealthProbe {
 public:
  explicit HealthProbe(int domain) : p_(domain) { EXPECT_EQ(port_.create(p_), DDS_RETCODE_OK); }

  // Until the latest health carries exactly `want` (every reason) and keeps it
  // for several health periods; the link state is returned in `state`.
  ::testing::AssertionResult counts_become(const Counts& want) {
    const double end = dds::wall_now() + kWaitS;
    double equal_since = -1.0;
    for (;;) {
      take();
      const double now = dds::wall_now();
      if (got_ == want) {
        if (equal_since < 0.0) equal_since = now;
        if (now - equal_since > 0.3) return ::testing::AssertionSuccess();
      } else {
        equal_since = -1.0;
      }
      if (now > end) {
        return ::testing::AssertionFailure() << "link rejections: want " << show(want) << "; got " << show(got_);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  // Until a health sample says run `run` in link state s.
  bool reaches(std::uint32_t run, dds::LinkState s) {
    const double end = dds::wall_now() + kWaitS;
    while (dds::wall_now() < end) {
      take();
      if (have_ && last_.run_id == run && last_.link_state == static_cast<std::uint8_t>(s)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  [[nodiscard]] const calib_msg_TaskHealth& last() const { return last_; }

 private:
  void take() {
    (void)port_.drain([&](const calib_msg_TaskHealth& h) {
      last_ = h;
      have_ = true;
      for (int r = 0; r < dds::kLinkRejectReasonCount; ++r) got_[static_cast<std::size_t>(r)] = h.link_rejected[r];
    });
  }
  dds::Participant p_;
  dds::ReaderPort<calib_msg_TaskHealth, 64> port_;
  calib_msg_TaskHealth last_{};
  bool have_{false};
  Counts got_{};
};

class LinkRejections : public ::testing::Test {
 protected:
  void SetUp() override { set_up_environment(); }
};

// ------------------------------------------------------------------ every reason, exact counts

TEST_F(LinkRejections, SamplesAndTicksBeforeTheConfigurationAreNotConfigured) {
  NodeThread node(kLinkDomain);
  ASSERT_TRUE(node.ok());
  HealthProbe health(kLinkDomain);
  SimSide sim(kLinkDomain);
  sim.centroid(5, 1);
  sim.gps_fix(5, 1);
  sim.sim_tick(5, 1, 1);
  EXPECT_TRUE(health.counts_become(counts({{LinkRejectReason::kNotConfigured, 3}})));
  EXPECT_EQ(health.last().link_state, static_cast<std::uint8_t>(dds::LinkState::kWaitingConfig));
}

TEST_F(LinkRejections, ImplausibleConfigurationsAreRejected) {
  NodeThread node(kLinkDomain);
  ASSERT_TRUE(node.ok());
  HealthProbe health(kLinkDomain);
  SimSide sim(kLinkDomain);
  static calib_msg_CalibrationConfig c{};
  static calib_msg_MarkerCatalogue k{};
  // A 1 m reading error (the onboard filter would trust nothing): refused by the conversion.
  config_msg(11, c);
  c.image_sigma = 1.0;
  catalogue_msg(11, k);
  ASSERT_EQ(sim.cat.write(k), DDS_RETCODE_OK);
  ASSERT_EQ(sim.cfg.write(c), DDS_RETCODE_OK);
  EXPECT_TRUE(health.counts_become(counts({{LinkRejectReason::kConfigRejected, 1}})));
  // A marker 1000 km under the ground.
  config_msg(12, c);
  catalogue_msg(12, k);
  for (double& x : k.entries[0].r_J) x *= 0.85;
  ASSERT_EQ(sim.cat.write(k), DDS_RETCODE_OK);
  ASSERT_EQ(sim.cfg.write(c), DDS_RETCODE_OK);
  EXPECT_TRUE(health.counts_become(counts({{LinkRejectReason::kConfigRejected, 2}})));
  // C*_EK not a rotation (a 1e-6 scale): CalibrationTask::init refuses it.
  config_msg(13, c);
  for (double& x : c.C_EK_model) x *= 1.0 + 1e-6;
  catalogue_msg(13, k);
  ASSERT_EQ(sim.cat.write(k), DDS_RETCODE_OK);
  ASSERT_EQ(sim.cfg.write(c), DDS_RETCODE_OK);
  EXPECT_TRUE(health.counts_become(counts({{LinkRejectReason::kConfigRejected, 3}})));
  EXPECT_EQ(health.last().link_state, static_cast<std::uint8_t>(dds::LinkState::kWaitingConfig));
  // The plausible one is taken.
  sim.configure(14);
  EXPECT_TRUE(health.reaches(14, dds::LinkState::kReady));
  EXPECT_TRUE(health.counts_become(counts({{LinkRejectReason::kConfigRejected, 3}})));
}

TEST_F(LinkRejections, SensorSampleReasons) {
  NodeThread node(kLinkDomain);
  ASSERT_TRUE(node.ok());
  HealthProbe health(kLinkDomain);
  SimSide sim(kLinkDomain);
  const std::uint32_t run = 21;
  sim.configure(run);
  ASSERT_TRUE(health.reaches(run, dds::LinkState::kReady));
  constexpr std::uint32_t kStaging = kCentroidStaging;
  sim.centroid(run + 1, 1);             // foreign_run
  sim.centroid(run, 1);                 // taken (pins the sim's writer)
  sim.centroid(run, 1);                 // stale_sample
  sim.centroid(run, 3);                 // sequence_gap, adopted
  sim.centroid(run, 2);                 // stale_sample
  sim.centroid(run, 3 + kStaging + 1);  // sequence_jump: more than the sim can have published
  sim.centroid(run, 3 + kStaging);      // sequence_gap: at the bound, adopted
  sim.centroid(run, 0xFFFFFFFFu);       // sequence_jump, not adopted ...
  sim.centroid(run, 3 + kStaging + 1);  // ... so the next one is taken
  for (std::uint32_t k = 1; k <= kGpsStaging + 1; ++k) sim.gps_fix(run, k);  // staging_overflow
  Counts want = counts({{LinkRejectReason::kForeignRun, 1},
                        {LinkRejectReason::kStaleSample, 2},
                        {LinkRejectReason::kSequenceGap, 2},
                        {LinkRejectReason::kSequenceJump, 2},
                        {LinkRejectReason::kStagingOverflow, 1}});
  EXPECT_TRUE(health.counts_become(want));
  // Another participant's writer of the same topic, with a plausible next seq.
  SimSide rogue(kLinkDomain);
  rogue.centroid(run, 3 + kStaging + 2);
  rogue.gps_fix(run, kGpsStaging + 2);
  want[static_cast<std::size_t>(LinkRejectReason::kForeignWriter)] = 2;
  EXPECT_TRUE(health.counts_become(want));
  // The pinned writer's next sample is still taken (no new count).
  sim.centroid(run, 3 + kStaging + 2);
  EXPECT_TRUE(health.counts_become(want));
  // Batches that carry no centroid (count 0, count beyond the bound): counted,
  // their seqs taken, so the next batch in sequence is no gap.
  sim.centroid(run, 3 + kStaging + 3, 0);
  sim.centroid(run, 3 + kStaging + 4, calib_msg_MAX_BATCH_CENTROIDS + 1);
  sim.centroid(run, 3 + kStaging + 5);
  want[static_cast<std::size_t>(LinkRejectReason::kMalformedBatch)] = 2;
  EXPECT_TRUE(health.counts_become(want));
}

TEST_F(LinkRejections, TickReasons) {
  NodeThread node(kLinkDomain);
  ASSERT_TRUE(node.ok());
  HealthProbe health(kLinkDomain);
  SimSide sim(kLinkDomain);
  const std::uint32_t run = 31;
  sim.configure(run);
  ASSERT_TRUE(health.reaches(run, dds::LinkState::kReady));
  constexpr std::uint32_t kCentroids = kCentroidStaging;
  sim.sim_tick(run + 1, 1, 0);          // foreign_run
  sim.sim_tick(run, 1, 1);              // queued: waits for its GPS fix
  sim.sim_tick(run, 1, 1);              // tick_out_of_order (a repeat)
  sim.sim_tick(run, 3, 1);              // sequence_jump: tick 2 skipped
  sim.sim_tick(run, 2, 0);              // sequence_jump: the GPS count goes back
  sim.sim_tick(run, 2, 1, kCentroids + 1);  // sequence_jump: more centroid batches than staged
  for (std::uint32_t k = 2; k <= kTicks; ++k) sim.sim_tick(run, k, 1, kCentroids);  // queued
  sim.sim_tick(run, kTicks + 1, 1, kCentroids);  // tick_queue_full
  SimSide rogue(kLinkDomain);
  rogue.sim_tick(run, kTicks + 1, 1, kCentroids, true);  // foreign_writer: a forged end of run
  const Counts want = counts({{LinkRejectReason::kForeignRun, 1},
                              {LinkRejectReason::kTickOutOfOrder, 1},
                              {LinkRejectReason::kSequenceJump, 3},
                              {LinkRejectReason::kTickQueueFull, 1},
                              {LinkRejectReason::kForeignWriter, 1}});
  EXPECT_TRUE(health.counts_become(want));
  EXPECT_EQ(health.last().last_tick_seq, 0u) << "nothing stepped yet";
  // The GPS fix and the centroids arrive: the 8 queued ticks step; the 9th is taken again.
  sim.gps_fix(run, 1);
  for (std::uint32_t k = 1; k <= kCentroids; ++k) sim.centroid(run, k);
  EXPECT_TRUE(health.reaches(run, dds::LinkState::kRunning));
  sim.sim_tick(run, kTicks + 1, 1, kCentroids);
  const double end = dds::wall_now() + kWaitS;
  while (health.last().last_tick_seq < kTicks + 1 && dds::wall_now() < end) EXPECT_TRUE(health.counts_become(want));
  EXPECT_EQ(health.last().last_tick_seq, kTicks + 1);
  EXPECT_FALSE(health.last().end_of_run) << "the forged last tick must not end the run";
}

TEST_F(LinkRejections, ControlMessagesCannotChangeARunningRun) {
  NodeThread node(kLinkDomain);
  ASSERT_TRUE(node.ok());
  HealthProbe health(kLinkDomain);
  SimSide sim(kLinkDomain);
  const std::uint32_t run = 41;
  sim.configure(run);
  ASSERT_TRUE(health.reaches(run, dds::LinkState::kReady));
  static calib_msg_CalibrationConfig c{};
  static calib_msg_MarkerCatalogue k{};
  // The run's own writer repeats its config: nothing to count.
  config_msg(run, c);
  ASSERT_EQ(sim.cfg.write(c), DDS_RETCODE_OK);
  // A new run id, then the same run with one marker moved by a metre.
  config_msg(run + 1, c);
  ASSERT_EQ(sim.cfg.write(c), DDS_RETCODE_OK);
  catalogue_msg(run, k);
  k.entries[0].r_J[0] += 1.0;
  ASSERT_EQ(sim.cat.write(k), DDS_RETCODE_OK);
  EXPECT_TRUE(health.counts_become(counts({{LinkRejectReason::kControlRefused, 2}})));
  // Another participant repeats the run's config word for word.
  SimSide rogue(kLinkDomain);
  config_msg(run, c);
  ASSERT_EQ(rogue.cfg.write(c), DDS_RETCODE_OK);
  EXPECT_TRUE(health.counts_become(
      counts({{LinkRejectReason::kControlRefused, 2}, {LinkRejectReason::kForeignWriter, 1}})));
  EXPECT_EQ(health.last().run_id, run);
  EXPECT_EQ(health.last().link_state, static_cast<std::uint8_t>(dds::LinkState::kReady));
}

// ------------------------------------------------------------------ a whole run with a rogue

// The Table 3 run in lock-step with a rogue participant that forges a last
// tick, a catalogue, a new run and a centroid mid-run: every forgery is
// refused and counted, the run completes, and the final estimate is the
// in-process replay's bit for bit (the clean run's; test_task_node_no_heap
// shows a clean run gives exactly that).
TEST_F(LinkRejections, RogueMidRunIsRefusedAndTheResultIsTheCleanRuns) {
  const sil::SilRun& run = table3();
  NodeThread node(kRogueRunDomain);
  ASSERT_TRUE(node.ok());
  sil::LockStepPlayer player(kRogueRunDomain);
  const std::uint32_t id = player.start_run(run);
  ASSERT_EQ(player.wait_ready(kWaitS), sil::LockStepPlayer::Wait::kOk) << player.readiness();
  SimSide rogue(kRogueRunDomain);
  static calib_msg_CalibrationConfig c{};
  static calib_msg_MarkerCatalogue k{};
  const std::size_t n = player.tick_count();
  ASSERT_GT(n, 400u);
  for (std::size_t t = 0; t < n; ++t) {
    ASSERT_TRUE(player.publish_samples(t));
    ASSERT_TRUE(player.publish_tick(t));
    ASSERT_EQ(player.wait_ack(static_cast<std::uint32_t>(t + 1), kWaitS), sil::LockStepPlayer::Wait::kOk) << t;
    ASSERT_EQ(player.last_ack_status(), calib_msg_ACK_OK) << t;
    if (t == 100) rogue.sim_tick(id, static_cast<std::uint32_t>(t + 2), 0, 0, true);  // a forged end of run
    if (t == 200) {  // the catalogue swapped: every marker 10 m east
      catalogue_msg(id, k);
      for (std::uint32_t e = 0; e < k.count; ++e) k.entries[e].r_J[1] += 10.0;
      ASSERT_EQ(rogue.cat.write(k), DDS_RETCODE_OK);
    }
    if (t == 300) {  // a new run mid-run
      config_msg(id ^ 0x5a5a5a5au, c);
      catalogue_msg(id ^ 0x5a5a5a5au, k);
      ASSERT_EQ(rogue.cat.write(k), DDS_RETCODE_OK);
      ASSERT_EQ(rogue.cfg.write(c), DDS_RETCODE_OK);
    }
    if (t == 400) rogue.centroid(id, 0xFFFFFFFFu);
  }
  ASSERT_EQ(node.join(), app::ExitReason::kEndOfRun);

  Counts got{};
  for (int r = 0; r < dds::kLinkRejectReasonCount; ++r) got[static_cast<std::size_t>(r)] = node.node().link().rejected[r];
  EXPECT_EQ(show(got), show(counts({{LinkRejectReason::kForeignWriter, 2}, {LinkRejectReason::kControlRefused, 3}})));
  EXPECT_EQ(node.node().link().ticks_incomplete, 0u);
  EXPECT_EQ(node.node().link().run_id, id);

  const OnboardConfig onboard = make_onboard_config(sim::sensor_noise(run.cfg), run.v.camera_model, run.v.C_EK_model);
  const ground::ReplayResult ref = ground::replay_task(run.v, ground::task_config_for(run.v, onboard, sim::sensor_noise(run.cfg)));
  const CalibrationEstimate& e = node.node().task().estimate();
  EXPECT_EQ(e.sequence, ref.estimate.sequence);
  EXPECT_EQ(e.markers_processed, ref.estimate.markers_processed);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(bits(e.theta_hat(i)), bits(ref.estimate.theta_hat(i))) << i;
  for (int i = 0; i < 9; ++i) EXPECT_EQ(bits(e.C_EK(i / 3, i % 3)), bits(ref.estimate.C_EK(i / 3, i % 3))) << i;
}

// ------------------------------------------------------------------ the monitor

// A task's output writers (estimate, health) on their own participant.
struct TaskSide {
  dds::Participant p;
  dds::WriterPort<calib_msg_CalibrationEstimate> est;
  dds::WriterPort<calib_msg_TaskHealth> health;
  std::uint32_t health_seq{0};

  // Waits until `readers` readers (the monitor's, and the test's if any) matched each writer.
  explicit TaskSide(int domain, int readers = 1) : p(domain) {
    EXPECT_EQ(dds::create_ports(p, est, health), DDS_RETCODE_OK);
    EXPECT_TRUE(wait_matched(est.writer, readers) && wait_matched(health.writer, readers))
        << "the monitor's readers did not match";
  }
  void estimate(std::uint32_t run, std::uint32_t seq, double theta1_arcsec) const {
    calib_msg_CalibrationEstimate m{};
    m.run_id = run;
    m.seq = seq;
    m.tick_seq = seq;
    m.theta_hat[0] = theta1_arcsec * kRadPerArcsec;
    dds::mat3_to(rot_exp(Vec3(m.theta_hat[0], 0.0, 0.0)), m.C_EK);
    dds::mat3_to(Mat3::Identity() * 1e-10, m.P);
    EXPECT_EQ(est.write(m), DDS_RETCODE_OK);
  }
  void report(std::uint32_t run, std::uint32_t estimate_seq, bool end) {
    calib_msg_TaskHealth h{};
    h.run_id = run;
    h.seq = ++health_seq;
    h.end_of_run = end;
    h.estimate_sequence = estimate_seq;
    h.link_state = static_cast<std::uint8_t>(end ? dds::LinkState::kFinished : dds::LinkState::kRunning);
    h.task_reason_count = static_cast<std::uint32_t>(kTaskRejectReasonCount);
    h.core_status_count = static_cast<std::uint32_t>(kStatusCount);
    h.link_reason_count = static_cast<std::uint32_t>(dds::kLinkRejectReasonCount);
    EXPECT_EQ(health.write(h), DDS_RETCODE_OK);
  }
};

class MonitorThread {
 public:
  explicit MonitorThread(const std::string& name) {
    out_ = std::filesystem::temp_directory_path() / ("calib-rogue-" + std::to_string(getpid()) + "-" + name);
    std::filesystem::remove_all(out_);
    ground::MonitorOptions opt;
    opt.domain = kMonitorDomain;
    opt.out_dir = out_.string();
    opt.timeout_s = 5.0;
    opt.truth_wait_s = 0.05;
    opt.plot = false;
    opt.quiet = true;
    thread_ = std::thread([this, opt] {
      code_ = ground::run_monitor(opt);
      done_ = true;
    });
  }
  ~MonitorThread() {
    if (thread_.joinable()) thread_.join();
    std::filesystem::remove_all(out_);
  }
  MonitorThread(const MonitorThread&) = delete;
  MonitorThread& operator=(const MonitorThread&) = delete;

  [[nodiscard]] bool done() const { return done_; }
  int join() {
    thread_.join();
    return code_;
  }
  [[nodiscard]] nlohmann::json summary() const {
    std::ifstream f(out_ / "summary.json");
    return nlohmann::json::parse(f, nullptr, false);
  }

 private:
  std::filesystem::path out_;
  std::thread thread_;
  std::atomic<bool> done_{false};
  int code_{-1};
};

class MonitorWriters : public ::testing::Test {
 protected:
  void SetUp() override { set_up_environment(); }
};

TEST_F(MonitorWriters, TwoEstimateWritersMakeTheResultAmbiguous) {
  MonitorThread monitor("two");
  TaskSide task(kMonitorDomain);
  TaskSide second(kMonitorDomain);
  task.estimate(7, 1, 10.0);
  task.report(7, 1, false);
  second.estimate(7, 1, 11.0);  // the same run from a second calib-task: held as a candidate
  task.estimate(7, 2, 12.0);    // the first writer is alive: the candidate is a conflict
  second.estimate(7, 3, 13.0);  // and so is all it writes from now on
  task.report(7, 2, true);
  EXPECT_EQ(monitor.join(), 3);
  const nlohmann::json s = monitor.summary();
  ASSERT_FALSE(s.is_discarded());
  EXPECT_EQ(s["ended"], "end_of_run");
  EXPECT_TRUE(s["ambiguous"].get<bool>());
  EXPECT_EQ(s["writers"]["calib_estimate"]["second_writers"].get<int>(), 1);
  EXPECT_EQ(s["writers"]["calib_health"]["second_writers"].get<int>(), 0);
  EXPECT_EQ(s["estimates_received"].get<int>(), 2) << "the second writer's estimate is not the task's";
  EXPECT_EQ(s["estimates_missing"].get<int>(), 0);
  EXPECT_EQ(s["final"]["seq"].get<int>(), 2);
}

TEST_F(MonitorWriters, ForgedEndOfRunFromASecondWriterIsNotTheResult) {
  MonitorThread monitor("forged");
  TaskSide task(kMonitorDomain);
  task.estimate(8, 1, 10.0);
  task.report(8, 1, false);
  TaskSide rogue(kMonitorDomain);
  rogue.estimate(8, 99, 2063.0);
  rogue.report(8, 99, true);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_FALSE(monitor.done()) << "the forged end-of-run health ended the monitor";
  task.estimate(8, 2, 12.0);
  task.report(8, 2, true);
  EXPECT_EQ(monitor.join(), 3);
  const nlohmann::json s = monitor.summary();
  ASSERT_FALSE(s.is_discarded());
  EXPECT_TRUE(s["ambiguous"].get<bool>());
  EXPECT_EQ(s["writers"]["calib_estimate"]["second_writers"].get<int>(), 1);
  EXPECT_EQ(s["writers"]["calib_health"]["second_writers"].get<int>(), 1);
  EXPECT_EQ(s["final"]["seq"].get<int>(), 2);
  EXPECT_NEAR(s["final"]["theta_hat_arcsec"][0].get<double>(), 12.0, 1e-9);
}

TEST_F(MonitorWriters, RestartedTaskIsANewIncarnationNotAConflict) {
  MonitorThread monitor("restart");
  // A reader of our own, to know when the first task's writers are gone (the
  // monitor's readers learn it the same way).
  dds::Participant probe_p(kMonitorDomain);
  dds::ReaderPort<calib_msg_CalibrationEstimate, 1> probe_est;
  dds::ReaderPort<calib_msg_TaskHealth, 1> probe_health;
  ASSERT_EQ(dds::create_ports(probe_p, probe_est, probe_health), DDS_RETCODE_OK);
  {
    TaskSide first(kMonitorDomain, 2);
    first.estimate(9, 1, 10.0);
    first.report(9, 1, false);
  }  // the first calib-task exits: its writers are gone
  const double end = dds::wall_now() + kWaitS;
  while ((probe_est.reader.matched() > 0 || probe_health.reader.matched() > 0) && dds::wall_now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(probe_est.reader.matched() + probe_health.reader.matched(), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  TaskSide restarted(kMonitorDomain);
  restarted.estimate(10, 1, 20.0);
  restarted.report(10, 1, true);
  EXPECT_EQ(monitor.join(), 0);
  const nlohmann::json s = monitor.summary();
  ASSERT_FALSE(s.is_discarded());
  EXPECT_FALSE(s["ambiguous"].get<bool>());
  EXPECT_EQ(s["writers"]["calib_estimate"]["incarnations"].get<int>(), 2);
  EXPECT_EQ(s["writers"]["calib_health"]["incarnations"].get<int>(), 2);
  EXPECT_EQ(s["run_id"], "0x0000000a");
  EXPECT_EQ(s["run_ids"].size(), 2u);
  EXPECT_NEAR(s["final"]["theta_hat_arcsec"][0].get<double>(), 20.0, 1e-9);
}

}  // namespace
}  // namespace calib
