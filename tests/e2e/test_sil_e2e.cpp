// End-to-end tests of the SIL rig: calib-task, calib-sim and calib-ground
// monitor as separate processes over loopback DDS (the repository's Cyclone
// config, a domain per test and a discovery tag per test process, so
// concurrent test runs never see each other). Every wait is bounded and every
// child is killed if a test fails early (Process's destructor).
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "calib/common/build_info.hpp"
#include "calib/dds/entities.hpp"
#include "calib/dds/environment.hpp"
#include "calib/dds/protocol.hpp"
#include "calib/dds/trace.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/sim/dataset.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "process.hpp"
#include "calib/sim/dds/lockstep_player.hpp"
#include "calib/sim/dds/sil_run.hpp"
#include "calib/task/onboard_tuning.hpp"

using calib::test::now_s;
using calib::test::Process;
namespace fs = std::filesystem;

namespace {

class SilE2E : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    name_ = info->name();
    // Discovery tag: this test's processes see each other and nothing else.
    const std::string tag = "e2e-" + std::to_string(getpid()) + "-" + name_;
    setenv("CALIB_DDS_TAG", tag.c_str(), 1);
    calib::dds::ensure_cyclone_config();  // CTest sets CYCLONEDDS_URI; this covers a manual run
    out_ = fs::path(CALIB_E2E_OUT_DIR) / name_;
    fs::remove_all(out_);
    fs::create_directories(out_);
  }

  std::string log(const char* what) const { return (out_ / (std::string(what) + ".log")).string(); }

  Process task(int domain, std::vector<std::string> extra) const {
    std::vector<std::string> a{CALIB_TASK_EXE, "--domain", std::to_string(domain)};
    a.insert(a.end(), extra.begin(), extra.end());
    return Process(a, log("task"));
  }
  Process monitor(int domain, const std::string& sub, double timeout_s) const {
    return Process({CALIB_GROUND_EXE, "monitor", "--domain", std::to_string(domain), "--out", (out_ / sub).string(),
                    "--timeout", std::to_string(timeout_s), "--quiet"},
                   log(sub.c_str()));
  }
  Process sim(int domain, std::vector<std::string> extra, int progress_every = 0) const {
    std::vector<std::string> a{CALIB_SIM_EXE, "--domain", std::to_string(domain), "--progress-every",
                               std::to_string(progress_every)};
    a.insert(a.end(), extra.begin(), extra.end());
    return Process(a, log("sim"));
  }

  // (a) body: the three processes on `domain`, calib-task with `task_extra`,
  // calib-sim with `sim_extra` and a progress line every `progress_every` ticks.
  void expect_run_bit_identical_to_replay(int domain, const std::vector<std::string>& task_extra,
                                          const std::vector<std::string>& sim_extra = {}, int progress_every = 0);

  // The three processes on `domain`, calib-sim with `sim_args` waiting for one
  // monitor: each must end with exit 0; summary is the monitor's summary.json.
  // Call it under ASSERT_NO_FATAL_FAILURE.
  void run_rig(int domain, std::vector<std::string> sim_args, nlohmann::json& summary) const {
    Process t = task(domain, {"--idle-timeout-s", "60"});
    Process m = monitor(domain, "monitor", 60.0);
    sim_args.insert(sim_args.end(), {"--wait-monitors", "1", "--discovery-timeout-s", "30"});
    Process s = sim(domain, sim_args);
    ASSERT_TRUE(t.started() && m.started() && s.started());
    const auto rs = s.wait_for(90.0);
    ASSERT_TRUE(rs.has_value()) << "calib-sim did not finish\n" << s.log();
    EXPECT_EQ(*rs, 0) << s.log();
    const auto rt = t.wait_for(15.0);
    ASSERT_TRUE(rt.has_value()) << t.log();
    EXPECT_EQ(*rt, 0) << t.log();
    const auto rm = m.wait_for(15.0);
    ASSERT_TRUE(rm.has_value()) << m.log();
    summary = read_json(out_ / "monitor" / "summary.json");
    ASSERT_FALSE(summary.is_null()) << m.log();
  }

  static nlohmann::json read_json(const fs::path& p) {
    std::ifstream f(p);
    if (!f) return {};
    return nlohmann::json::parse(f, nullptr, false);
  }

  std::string name_;
  fs::path out_;
};

// The in-process run of the same scenario, seed and variant: ground::replay_task
// with the TaskConfig the ground tool builds (not the one calib-task builds
// from the config topic: the comparison checks that path too).
struct Reference {
  calib::sil::SilRun run;
  calib::ground::ReplayResult replay;
};
const Reference& reference() {
  static const Reference ref = [] {
    Reference r;
    r.run = calib::sil::make_sil_run(calib::sil::SilOptions{});
    const calib::sim::VariantData& v = r.run.v;
    const calib::OnboardConfig onboard =
        calib::make_onboard_config(calib::sim::sensor_noise(r.run.cfg), v.camera_model, v.C_EK_model);
    r.replay = calib::ground::replay_task(v, calib::ground::task_config_for(v, onboard, calib::sim::sensor_noise(r.run.cfg)), true);
    return r;
  }();
  return ref;
}

std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }
double from_hex(const std::string& s) { return std::strtod(s.c_str(), nullptr); }

// estimates.csv: seq -> theta_hat (rad), parsed from %.17g (round-trips exactly).
std::vector<std::pair<std::uint32_t, calib::Vec3>> read_estimates(const fs::path& p) {
  std::vector<std::pair<std::uint32_t, calib::Vec3>> rows;
  std::ifstream f(p);
  std::string line;
  while (std::getline(f, line) && line.rfind('#', 0) == 0) {
  }  // the provenance comments, then the header
  while (std::getline(f, line)) {
    if (line.rfind('#', 0) == 0) continue;  // the record again at the end
    std::vector<std::string> c;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) c.push_back(cell);
    if (c.size() < 8) continue;
    rows.emplace_back(static_cast<std::uint32_t>(std::stoul(c[1])),
                      calib::Vec3(std::strtod(c[5].c_str(), nullptr), std::strtod(c[6].c_str(), nullptr),
                                  std::strtod(c[7].c_str(), nullptr)));
  }
  return rows;
}

// health.csv: a strictly increasing time column, numeric state codes named in
// its comments, the run ending finished and at the end of the run.
void expect_health_log(const fs::path& p) {
  std::ifstream f(p);
  std::string line, codes;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  while (std::getline(f, line)) {
    if (line.rfind("# link_state_code: ", 0) == 0) codes = line;
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> c;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) c.push_back(cell);
    (header.empty() ? header : rows.emplace_back()) = c;
  }
  using calib::dds::LinkState;
  const int finished = static_cast<int>(LinkState::kFinished);
  EXPECT_NE(codes.find(std::to_string(finished) + " " + calib::dds::to_string(LinkState::kFinished)), std::string::npos)
      << codes;
  ASSERT_GE(header.size(), 6u);
  ASSERT_EQ(header[0], "monitor_time_s");
  ASSERT_EQ(header[3], "task_state_code");
  ASSERT_EQ(header[4], "link_state_code");
  ASSERT_GT(rows.size(), 2u);
  double last = -1.0;
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), header.size());
    const double t = std::strtod(r[0].c_str(), nullptr);
    EXPECT_GT(t, last);
    last = t;
    const long state = std::strtol(r[4].c_str(), nullptr, 10);
    EXPECT_TRUE(state >= 0 && state < static_cast<long>(LinkState::kCount)) << r[4];
  }
  EXPECT_EQ(rows.back()[4], std::to_string(finished));
  EXPECT_EQ(rows.back()[5], "1");  // end_of_run
}

void expect_final_matches_replay(const nlohmann::json& s, const calib::ground::ReplayResult& replay = reference().replay) {
  const calib::CalibrationEstimate& e = replay.estimate;
  ASSERT_TRUE(s.contains("final")) << s.dump(2);
  const auto& fin = s["final"];
  EXPECT_EQ(fin["seq"].get<std::uint32_t>(), e.sequence);
  EXPECT_EQ(fin["markers_processed"].get<std::uint32_t>(), e.markers_processed);
  EXPECT_EQ(fin["accepted"].get<std::uint32_t>(), e.accepted);
  for (int i = 0; i < 3; ++i) {
    const double got = from_hex(fin["theta_hat_hex"][i].get<std::string>());
    EXPECT_EQ(bits(got), bits(e.theta_hat(i)))
        << "theta_hat(" << i << "): DDS " << fin["theta_hat_hex"][i].get<std::string>() << " vs in-process "
        << std::hexfloat << e.theta_hat(i);
  }
  for (int k = 0; k < 9; ++k) {
    EXPECT_EQ(bits(from_hex(fin["C_EK_hex"][k].get<std::string>())), bits(e.C_EK(k / 3, k % 3))) << "C_EK " << k;
  }
}

// (a) The three processes, the Table 3 scenario, variant 0: the task's final
// theta_hat (and every intermediate estimate) is bit-identical to the
// in-process replay; the health counters equal the replay's. The default
// calib-task processes each tick in the tick reader's listener; (a'') the same
// with --tick-in-loop (the loop's thread).
TEST_F(SilE2E, TaskOverDdsIsBitIdenticalToInProcessReplay) { expect_run_bit_identical_to_replay(151, {}); }

TEST_F(SilE2E, TickInLoopModeIsBitIdenticalToInProcessReplay) {
  expect_run_bit_identical_to_replay(219, {"--tick-in-loop"});
}

// (a3) calib-sim plays the next tick from its ack reader's listener by
// default (the runs above: one span for the whole run); the same bits with
// --ack-in-loop (each ack waited for in its main thread), and with spans that
// end every 97 ticks (a progress line each: the main thread takes over and
// starts the next span).
TEST_F(SilE2E, AckInLoopModeIsBitIdenticalToInProcessReplay) {
  expect_run_bit_identical_to_replay(223, {}, {"--ack-in-loop"});
}

TEST_F(SilE2E, AckListenerSpansOf97TicksAreBitIdenticalToInProcessReplay) {
  expect_run_bit_identical_to_replay(224, {}, {}, 97);
}

void SilE2E::expect_run_bit_identical_to_replay(int domain, const std::vector<std::string>& task_extra,
                                                const std::vector<std::string>& sim_extra, int progress_every) {
  std::vector<std::string> task_args{"--idle-timeout-s", "60"};
  task_args.insert(task_args.end(), task_extra.begin(), task_extra.end());
  std::vector<std::string> sim_args{"--wait-monitors", "1", "--discovery-timeout-s", "30"};
  sim_args.insert(sim_args.end(), sim_extra.begin(), sim_extra.end());
  const Reference& ref = reference();
  Process t = task(domain, task_args);
  Process m = monitor(domain, "monitor", 60.0);
  Process s = sim(domain, sim_args, progress_every);
  ASSERT_TRUE(t.started() && m.started() && s.started());
  const auto rs = s.wait_for(90.0);
  ASSERT_TRUE(rs.has_value()) << "calib-sim did not finish\n" << s.log();
  EXPECT_EQ(*rs, 0) << s.log();
  const auto rt = t.wait_for(15.0);
  ASSERT_TRUE(rt.has_value()) << "calib-task did not exit at the end of the run\n" << t.log();
  EXPECT_EQ(*rt, 0) << t.log();
  const auto rm = m.wait_for(15.0);
  ASSERT_TRUE(rm.has_value()) << "monitor did not end\n" << m.log();
  EXPECT_EQ(*rm, 0) << m.log();

  const nlohmann::json summary = read_json(out_ / "monitor" / "summary.json");
  ASSERT_FALSE(summary.is_null()) << m.log();
  EXPECT_EQ(summary["ended"], "end_of_run");
  expect_final_matches_replay(summary);
  // Provenance: the scenario the sim played, by the hash of its file, and who wrote the logs.
  ASSERT_TRUE(summary.contains("provenance")) << summary.dump(2);
  EXPECT_EQ(summary["provenance"]["scenario_sha256"], ref.run.cfg.source.sha256);
  EXPECT_EQ(ref.run.cfg.source.sha256.size(), 64u);
  EXPECT_NE(summary["provenance"]["command_line"].get<std::string>().find(" monitor --domain " + std::to_string(domain) + " "), std::string::npos);
  {
    std::ifstream f(out_ / "monitor" / "truth.csv");
    const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    EXPECT_EQ(text.rfind("# program: calib-ground\n", 0), 0u) << text;
    EXPECT_NE(text.find(",table3," + ref.run.cfg.source.sha256 + ","), std::string::npos) << text;
    EXPECT_NE(text.find("\n# scenario_sha256: " + ref.run.cfg.source.sha256 + "\n"), std::string::npos) << text;
  }

  expect_health_log(out_ / "monitor" / "health.csv");
  // The mode the task ran in is the one asked for.
  const bool in_loop = std::find(task_extra.begin(), task_extra.end(), "--tick-in-loop") != task_extra.end();
  EXPECT_NE(t.log().find(in_loop ? "ticks processed in the loop's thread" : "ticks processed in the tick reader's listener"),
            std::string::npos)
      << t.log();
  const bool ack_in_loop = std::find(sim_extra.begin(), sim_extra.end(), "--ack-in-loop") != sim_extra.end();
  EXPECT_NE(s.log().find(ack_in_loop ? "playing (each ack waited for in the main thread: --ack-in-loop)"
                                     : "playing (the next tick played from the ack reader's listener)"),
            std::string::npos)
      << s.log();
  // A progress line at every progress_every-th tick and at the last: where each span of the listener ends.
  if (progress_every > 0) {
    const std::string log = s.log();
    const std::size_t n = ref.run.ticks.size(), every = static_cast<std::size_t>(progress_every);
    std::size_t lines = 0;
    for (std::size_t pos = log.find("calib-sim: tick "); pos != std::string::npos; pos = log.find("calib-sim: tick ", pos + 1)) {
      ++lines;
    }
    EXPECT_EQ(lines, n / every + (n % every != 0 ? 1 : 0)) << log;
    EXPECT_NE(log.find("calib-sim: tick " + std::to_string(n) + "/" + std::to_string(n) + " "), std::string::npos) << log;
    EXPECT_NE(log.find("calib-sim: tick " + std::to_string(every) + "/"), std::string::npos) << log;
  }

  // Every estimate the monitor logged equals the replay's history bit for bit.
  const auto rows = read_estimates(out_ / "monitor" / "estimates.csv");
  EXPECT_EQ(rows.size(), ref.replay.history.size());
  for (const auto& [seq, theta] : rows) {
    ASSERT_GE(seq, 1u);
    ASSERT_LE(seq, ref.replay.history.size());
    const calib::Vec3& want = ref.replay.history[seq - 1].theta_hat;
    for (int i = 0; i < 3; ++i) EXPECT_EQ(bits(theta(i)), bits(want(i))) << "estimate " << seq << " axis " << i;
  }

  // Health: the task counted exactly what the in-process task counted.
  const auto& h = summary["health"];
  const calib::TaskHealth& rh = ref.replay.health;
  EXPECT_EQ(h["ticks"].get<std::uint32_t>(), rh.ticks);
  EXPECT_EQ(h["ticks_incomplete"].get<std::uint32_t>(), 0u);
  EXPECT_EQ(h["star_tracker"]["received"].get<std::uint32_t>(), rh.star_tracker.received);
  EXPECT_EQ(h["star_tracker"]["rejected"].get<std::uint32_t>(), rh.star_tracker.rejected_total);
  EXPECT_EQ(h["gps"]["received"].get<std::uint32_t>(), rh.gps.received);
  EXPECT_EQ(h["centroid"]["received"].get<std::uint32_t>(), rh.centroid.received);
  EXPECT_EQ(h["centroid"]["rejected"].get<std::uint32_t>(), rh.centroid.rejected_total);
  EXPECT_EQ(h["centroids_applied"].get<std::uint32_t>(), rh.centroids_applied);
  EXPECT_FALSE(h.contains("link_rejected")) << h.dump(2);
  EXPECT_TRUE(fs::exists(out_ / "monitor" / "convergence.png")) << m.log();
  EXPECT_TRUE(summary.contains("error_arcsec"));
}

// (a') A data set (the checked-in example, docs/data-format.md) played by
// calib-sim --replay: calib-task's estimates are the in-process replay of the
// same set (ground::replay_task(DataSet)) bit for bit.
TEST_F(SilE2E, DataSetReplayOverDdsIsBitIdenticalToInProcessReplay) {
  const int domain = 197;
  const std::string dir = std::string(CALIB_EXAMPLE_DATA_DIR) + "/table3";
  const calib::ground::ReplayResult ref = calib::ground::replay_task(calib::sim::read_dataset(dir), true);
  nlohmann::json summary;
  ASSERT_NO_FATAL_FAILURE(run_rig(domain, {"--replay", dir}, summary));
  expect_final_matches_replay(summary, ref);
  const auto rows = read_estimates(out_ / "monitor" / "estimates.csv");
  EXPECT_EQ(rows.size(), ref.history.size());
  for (const auto& [seq, theta] : rows) {
    ASSERT_GE(seq, 1u);
    ASSERT_LE(seq, ref.history.size());
    for (int i = 0; i < 3; ++i) EXPECT_EQ(bits(theta(i)), bits(ref.history[seq - 1].theta_hat(i))) << seq;
  }
  EXPECT_EQ(summary["health"]["centroid"]["received"].get<std::uint32_t>(), ref.health.centroid.received);
}

// (a'') A scenario with a [faults] section (sim/faults.hpp): calib-sim plays
// the faulted stream - NaN, duplicated, reordered and late samples, jumps,
// dropouts - exactly as the in-process replay plays it, so calib-task refuses
// the same samples and ends on the same estimate bit for bit.
TEST_F(SilE2E, FaultedScenarioOverDdsIsBitIdenticalToInProcessReplay) {
  const int domain = 189;  // 198 is the recorder's (test_record.cpp)
  calib::sil::SilOptions opt;
  opt.scenario_path = std::string(calib::scenario_dir()) + "/faults_table3.toml";
  const calib::sil::SilRun run = calib::sil::make_sil_run(opt);
  const calib::sim::VariantData& v = run.v;
  const calib::ground::ReplayResult ref = calib::ground::replay_task(
      v, calib::ground::task_config_for(
             v, calib::make_onboard_config(calib::sim::sensor_noise(run.cfg), v.camera_model, v.C_EK_model),
             calib::sim::sensor_noise(run.cfg)));
  ASSERT_GT(ref.health.star_tracker.rejected_total, 0u);  // the faults are there
  nlohmann::json summary;
  ASSERT_NO_FATAL_FAILURE(run_rig(domain, {"--scenario", opt.scenario_path}, summary));
  expect_final_matches_replay(summary, ref);
  const auto& h = summary["health"];
  for (const char* input : {"star_tracker", "gps", "centroid"}) {
    const calib::InputCounters& c = std::string(input) == "star_tracker" ? ref.health.star_tracker
                                    : std::string(input) == "gps"        ? ref.health.gps
                                                                         : ref.health.centroid;
    EXPECT_EQ(h[input]["received"].get<std::uint32_t>(), c.received) << input;
    EXPECT_EQ(h[input]["rejected"].get<std::uint32_t>(), c.rejected_total) << input;
  }
  EXPECT_EQ(h["centroids_applied"].get<std::uint32_t>(), ref.health.centroids_applied);
}

// (a3) The onboard tuning for a moving theta travels from calib-sim's
// options over the config topic to the task (docs/tracking.md): the harmonic
// and rate states and a random walk on Table 3's data give the in-process
// replay's estimate with the same tuning bit for bit, and not the
// constant-theta filter's. The walk differs per axis (the topic carries three).
TEST_F(SilE2E, OnboardMotionTuningFromTheSimIsBitIdenticalToInProcessReplay) {
  const int domain = 220;
  calib::sil::SilOptions opt;
  opt.onboard_rw_arcsec_per_sqrt_hour = calib::Vec3(0.5, 0.25, 2.0);  // per axis, as the rig's options below
  opt.onboard_harmonic_sigma_arcsec = 5.0;
  opt.onboard_rate_sigma_arcsec_per_day = 10.0;
  const calib::sil::SilRun run = calib::sil::make_sil_run(opt);
  ASSERT_EQ(run.setup.onboard.harmonics, calib::kMaxMotionHarmonics);
  ASSERT_GT(run.setup.onboard.harmonic_period_s, 5000.0);  // the Kepler period of Table 3's orbit
  // The units of calib-ground campaign's --rw, --harmonic, --harmonic-rate.
  EXPECT_DOUBLE_EQ(run.setup.onboard.theta_random_walk(0), std::pow(0.5 * calib::kRadPerArcsec, 2) / 3600.0);
  EXPECT_DOUBLE_EQ(run.setup.onboard.theta_random_walk(1), std::pow(0.25 * calib::kRadPerArcsec, 2) / 3600.0);
  EXPECT_DOUBLE_EQ(run.setup.onboard.theta_random_walk(2), std::pow(2.0 * calib::kRadPerArcsec, 2) / 3600.0);
  EXPECT_DOUBLE_EQ(run.setup.onboard.harmonic_sigma_rad, 5.0 * calib::kRadPerArcsec);
  EXPECT_DOUBLE_EQ(run.setup.onboard.theta_rate_sigma_rad_per_s, 10.0 * calib::kRadPerArcsec / 86400.0);
  const calib::ground::ReplayResult ref = calib::ground::replay_task(run.v, calib::dds::task_config(run.setup));
  ASSERT_GT(ref.estimate.accepted, 0u);
  nlohmann::json summary;
  ASSERT_NO_FATAL_FAILURE(
      run_rig(domain, {"--onboard-rw", "0.5", "0.25", "2", "--onboard-harmonic", "5", "--onboard-harmonic-rate", "10"},
              summary));
  expect_final_matches_replay(summary, ref);
  EXPECT_NE(bits(ref.estimate.theta_hat(0)), bits(reference().replay.estimate.theta_hat(0)));  // the tuning acted
}

// (b) A monitor that joins after the run still gets the latest estimate
// (transient-local + durability service keep-last 1) and the final health.
// (a4) The player's ack-listener mode itself, against a real calib-task: a
// span plays up to its end and no further, a span of one tick plays that tick
// only, each tick is stamped once where its samples' first write starts and
// once where its ack is taken (the interval bench_dds_latency reports), the
// next tick starting after the previous ack; the guard (a signal) stops a
// span; an ack that is not OK (a tick's
// samples skipped by rewind: INCOMPLETE after calib-task's --sample-wait-s) stops the
// span and comes back to the calling thread.
TEST_F(SilE2E, AckListenerSpansStopAtTheirEndAndAtAnAckNotOk) {
  using Wait = calib::sil::LockStepPlayer::Wait;
  using calib::dds::TracePoint;
  const int domain = 225;
  const calib::sil::SilRun& run = reference().run;
  const std::size_t n = run.ticks.size();
  ASSERT_GT(n, 400u);
  Process t = task(domain, {"--idle-timeout-s", "30", "--sample-wait-s", "0.2"});
  ASSERT_TRUE(t.started());
  calib::sil::LockStepPlayer player(domain);
  player.set_ack_listener(true);
  ASSERT_TRUE(player.ack_listener());
  auto trace = std::make_unique<calib::dds::LatencyTrace>();
  player.set_trace(trace.get());
  const std::uint32_t id = player.start_run(run);
  ASSERT_EQ(player.wait_ready(30.0), Wait::kOk) << player.readiness() << t.log();

  const auto span = [&](std::size_t k, std::size_t end) {
    EXPECT_TRUE(player.play_on(k, end));
    return player.wait_played(10.0);
  };
  ASSERT_EQ(span(0, 10), Wait::kOk) << t.log();
  EXPECT_EQ(player.last_ack_seq(), 10u);
  EXPECT_EQ(player.played(), 10u);
  EXPECT_EQ(player.last_ack_status(), calib_msg_ACK_OK);
  ASSERT_EQ(span(10, 10), Wait::kOk);  // end <= k + 1: tick k alone
  EXPECT_EQ(player.last_ack_seq(), 11u);
  ASSERT_EQ(span(11, 300), Wait::kOk);
  EXPECT_EQ(player.last_ack_seq(), 300u);
  EXPECT_EQ(player.last_ack_status(), calib_msg_ACK_OK);

  std::vector<std::int64_t> begin(301, -1), taken(301, -1);
  std::vector<int> n_begin(301, 0), n_taken(301, 0);
  for (std::uint32_t i = 0; i < trace->size(); ++i) {
    const calib::dds::TraceStamp& st = trace->at(i);
    if (st.run != id || st.seq == 0 || st.seq > 300) continue;
    if (st.point == TracePoint::kSimSamplesBegin) {
      begin[st.seq] = st.ns;
      ++n_begin[st.seq];
    }
    if (st.point == TracePoint::kSimAckTaken) {
      taken[st.seq] = st.ns;
      ++n_taken[st.seq];
    }
  }
  for (std::uint32_t seq = 1; seq <= 300; ++seq) {
    ASSERT_EQ(n_begin[seq], 1) << seq;
    ASSERT_EQ(n_taken[seq], 1) << seq;
    EXPECT_GT(taken[seq], begin[seq]) << seq;
    if (seq > 1) {
      EXPECT_GE(begin[seq], taken[seq - 1]) << seq;
    }
  }

  // The guard set (what a signal does) stops a span within a tick, and the
  // listener plays nothing more. The wait says interrupted, or OK if the
  // last tick played was acknowledged before it looked (calib-sim then sees
  // the signal before its next span).
  ASSERT_TRUE(player.play_on(300, n));
  ASSERT_EQ(dds_set_guardcondition(player.guard(), true), DDS_RETCODE_OK);
  const Wait stopped = player.wait_played(10.0);
  EXPECT_TRUE(stopped == Wait::kInterrupted || stopped == Wait::kOk) << static_cast<int>(stopped);
  const std::uint32_t at = player.played();
  EXPECT_LT(at, n);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(player.played(), at);
  ASSERT_EQ(dds_set_guardcondition(player.guard(), false), DDS_RETCODE_OK);
  ASSERT_EQ(player.wait_ack(at, 10.0), Wait::kOk);  // the last tick played is acknowledged
  ASSERT_EQ(player.last_ack_seq(), at);

  // Tick `at`'s samples counted as sent but never written (the cursor moved
  // past them): its SimTick announces samples calib-task never gets, and is
  // acknowledged INCOMPLETE after --sample-wait-s.
  player.rewind(at + 1);
  ASSERT_EQ(span(at, at + 5), Wait::kOk) << t.log();
  EXPECT_EQ(player.last_ack_seq(), at + 1);
  EXPECT_EQ(player.played(), at + 1);
  EXPECT_EQ(player.last_ack_status(), calib_msg_ACK_INCOMPLETE);
  EXPECT_EQ(player.foreign_acks(), 0u);
  t.signal(SIGTERM);
  const auto rt = t.wait_for(15.0);
  ASSERT_TRUE(rt.has_value()) << t.log();
}

// (a5) The player reads the task's health only until a run is ready (it
// needs its estimate readers: --wait-monitors) and closes its health reader
// for the play; each run opens it again, so the second run of a serving task
// waits for the monitor as the first did.
TEST_F(SilE2E, PlayerWaitsForMonitorsInEveryRun) {
  using Wait = calib::sil::LockStepPlayer::Wait;
  const int domain = 226;
  const calib::sil::SilRun& run = reference().run;
  Process t = task(domain, {"--serve", "--idle-timeout-s", "30"});
  ASSERT_TRUE(t.started());
  // A monitor's stand-in: a reader of the estimate, which the task counts in its health.
  calib::dds::Participant p(domain);
  ASSERT_TRUE(p.ok());
  calib::dds::Topic topic = calib::dds::Topic::of<calib_msg_CalibrationEstimate>(p);
  calib::dds::Reader<calib_msg_CalibrationEstimate> reader(p, topic);
  ASSERT_TRUE(reader.ok());
  calib::sil::LockStepPlayer player(domain);
  player.set_ack_listener(true);
  for (int r = 0; r < 2; ++r) {
    player.start_run(run);
    ASSERT_EQ(player.wait_ready(20.0, 1), Wait::kOk) << "run " << r << ": " << player.readiness() << t.log();
    ASSERT_TRUE(player.play_on(0, run.ticks.size()));
    ASSERT_EQ(player.wait_played(10.0), Wait::kOk) << "run " << r << t.log();
    EXPECT_EQ(player.last_ack_seq(), run.ticks.size()) << "run " << r;
    EXPECT_EQ(player.last_ack_status(), calib_msg_ACK_OK) << "run " << r;
  }
  t.signal(SIGTERM);
  const auto rt = t.wait_for(15.0);
  ASSERT_TRUE(rt.has_value()) << t.log();
}

TEST_F(SilE2E, LateJoiningMonitorReceivesLatestEstimate) {
  const int domain = 152;
  Process t = task(domain, {"--idle-timeout-s", "60", "--linger-s", "40"});
  Process s = sim(domain, {"--discovery-timeout-s", "30"});
  const auto rs = s.wait_for(90.0);
  ASSERT_TRUE(rs.has_value()) << s.log();
  ASSERT_EQ(*rs, 0) << s.log();
  ASSERT_TRUE(t.running()) << "calib-task should linger\n" << t.log();

  Process m = monitor(domain, "late_monitor", 15.0);
  const auto rm = m.wait_for(30.0);
  ASSERT_TRUE(rm.has_value()) << m.log();
  EXPECT_EQ(*rm, 0) << m.log();
  const nlohmann::json summary = read_json(out_ / "late_monitor" / "summary.json");
  ASSERT_FALSE(summary.is_null()) << m.log();
  EXPECT_EQ(summary["ended"], "end_of_run") << m.log();
  EXPECT_EQ(summary["estimates_received"].get<int>(), 1) << "durability service keep-last 1: only the latest";
  expect_final_matches_replay(summary);

  t.signal(SIGTERM);
  const auto rt = t.wait_for(10.0);
  ASSERT_TRUE(rt.has_value()) << "calib-task did not exit on SIGTERM\n" << t.log();
  EXPECT_EQ(*rt, 0) << t.log();
}

// (b2) `monitor --next-run` against a --serve task: the run that ended before
// the monitor joined (its durability-service samples) is not followed; the
// summary is of the next run. Run 1 plays variant 1, run 2 variant 0, so a
// summary of run 1 would not match the in-process replay of variant 0.
TEST_F(SilE2E, NextRunMonitorSkipsTheRunThatEndedBeforeItJoined) {
  const int domain = 217;
  Process t = task(domain, {"--serve", "--idle-timeout-s", "60"});
  Process s1({CALIB_SIM_EXE, "--domain", std::to_string(domain), "--progress-every", "0", "--variant", "1",
              "--discovery-timeout-s", "30"},
             log("sim1"));
  const auto r1 = s1.wait_for(90.0);
  ASSERT_TRUE(r1.has_value()) << s1.log();
  ASSERT_EQ(*r1, 0) << s1.log();

  Process m({CALIB_GROUND_EXE, "monitor", "--domain", std::to_string(domain), "--out", (out_ / "monitor").string(),
             "--timeout", "60", "--quiet", "--no-plot", "--next-run"},
            log("monitor"));
  // Run 1's end reaches the monitor (the task's last health, transient-local)
  // only while no other run has replaced it: run 2 starts after it was seen.
  const char* const skipped = "had ended before the monitor joined; waiting for the next run";
  const double deadline = now_s() + 20.0;
  while (m.log().find(skipped) == std::string::npos && now_s() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_NE(m.log().find(skipped), std::string::npos) << m.log();
  Process s2({CALIB_SIM_EXE, "--domain", std::to_string(domain), "--progress-every", "0", "--variant", "0",
              "--wait-monitors", "1", "--discovery-timeout-s", "30"},
             log("sim2"));
  const auto r2 = s2.wait_for(90.0);
  ASSERT_TRUE(r2.has_value()) << s2.log();
  EXPECT_EQ(*r2, 0) << s2.log();
  const auto rm = m.wait_for(30.0);
  ASSERT_TRUE(rm.has_value()) << m.log();
  EXPECT_EQ(*rm, 0) << m.log();
  const nlohmann::json summary = read_json(out_ / "monitor" / "summary.json");
  ASSERT_FALSE(summary.is_null()) << m.log();
  EXPECT_EQ(summary["ended"], "end_of_run") << m.log();
  expect_final_matches_replay(summary);

  t.signal(SIGTERM);
  const auto rt = t.wait_for(10.0);
  ASSERT_TRUE(rt.has_value()) << t.log();
  EXPECT_EQ(*rt, 0) << t.log();
}

// (c) Killing the sim mid-run leaves the task alive, publishing health that
// reports the stalled link; SIGTERM then ends it cleanly.
TEST_F(SilE2E, KilledSimLeavesTaskAliveAndReporting) {
  const int domain = 153;
  Process t = task(domain, {"--idle-timeout-s", "0", "--stall-s", "1", "--health-period-s", "0.25"});
  // Paced so that the run is still in progress when it is killed.
  Process s = sim(domain, {"--realtime-factor", "1", "--discovery-timeout-s", "30"});

  calib::dds::Participant p(domain);
  ASSERT_TRUE(p.ok());
  calib::dds::Topic topic = calib::dds::Topic::of<calib_msg_TaskHealth>(p);
  calib::dds::Reader<calib_msg_TaskHealth> reader(p, topic);
  ASSERT_TRUE(reader.ok());
  calib::dds::TakeBuffer<calib_msg_TaskHealth, 32> buf;
  calib_msg_TaskHealth last{};
  int received = 0;
  const auto take = [&] {
    const dds_return_t n = buf.take(reader);
    for (int i = 0; i < n; ++i) {
      if (!buf.valid(i)) continue;
      last = buf[i];
      ++received;
    }
  };

  // Wait until the task has stepped a few ticks.
  double end = now_s() + 60.0;
  while (now_s() < end && !(last.last_tick_seq >= 8)) {
    take();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_GE(last.last_tick_seq, 8u) << s.log() << t.log();
  s.signal(SIGKILL);
  ASSERT_TRUE(s.wait_for(5.0).has_value());
  const std::uint32_t tick_at_kill = last.last_tick_seq;

  // The task stays alive and keeps reporting; the link goes to "stalled".
  const int before = received;
  end = now_s() + 20.0;
  while (now_s() < end && last.link_state != static_cast<std::uint8_t>(calib::dds::LinkState::kStalled)) {
    take();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(last.link_state, static_cast<std::uint8_t>(calib::dds::LinkState::kStalled)) << t.log();
  const double stalled_at = now_s();
  while (now_s() < stalled_at + 1.5) {
    take();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(t.running()) << t.log();
  EXPECT_GE(received - before, 4) << "health must keep coming after the sim died";
  EXPECT_GT(last.seconds_since_tick, 1.0);
  EXPECT_LE(last.last_tick_seq, tick_at_kill + 1);
  EXPECT_FALSE(last.end_of_run);

  t.signal(SIGTERM);
  const auto rt = t.wait_for(10.0);
  ASSERT_TRUE(rt.has_value()) << "calib-task did not exit on SIGTERM\n" << t.log();
  EXPECT_EQ(*rt, 0) << t.log();
  // Its last word is the shutdown state.
  end = now_s() + 2.0;
  while (now_s() < end && last.link_state != static_cast<std::uint8_t>(calib::dds::LinkState::kShutdown)) {
    take();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(last.link_state, static_cast<std::uint8_t>(calib::dds::LinkState::kShutdown));
}

// The task alone ends by itself after its idle timeout (exit code 3).
TEST_F(SilE2E, TaskExitsAfterIdleTimeout) {
  Process t = task(154, {"--idle-timeout-s", "1.5"});
  const auto rt = t.wait_for(20.0);
  ASSERT_TRUE(rt.has_value()) << t.log();
  EXPECT_EQ(*rt, 3) << t.log();
}

// The sim alone gives up after its discovery timeout (exit code 3).
TEST_F(SilE2E, SimExitsWhenNoTaskAppears) {
  Process s = sim(155, {"--discovery-timeout-s", "2"});
  const auto rs = s.wait_for(60.0);
  ASSERT_TRUE(rs.has_value()) << s.log();
  EXPECT_EQ(*rs, 3) << s.log();
}

// Two calib-task processes on one domain: both configure and acknowledge every
// tick. The sim keeps the writer of the first READY ack as the task's and
// ignores the other's acks, then says the run is ambiguous (exit 6); the
// monitor sees a second writer of estimate, health and ack (exit 3).
TEST_F(SilE2E, TwoTasksOnOneDomainMakeTheRunAmbiguous) {
  const int domain = 156;
  // The task whose READY came second may have been configured after the first
  // tick; it then refuses every later tick (sequence_jump) and ends by its idle timeout.
  // The monitor may have taken that task's health for the task's; it then ends
  // by its timeout, still with exit 3 (ambiguous takes precedence).
  Process t1 = task(domain, {"--idle-timeout-s", "5"});
  Process t2({CALIB_TASK_EXE, "--domain", std::to_string(domain), "--idle-timeout-s", "5"}, log("task2"));
  Process m = monitor(domain, "monitor", 5.0);
  Process s = sim(domain, {"--wait-monitors", "1", "--discovery-timeout-s", "30"});
  ASSERT_TRUE(t1.started() && t2.started() && m.started() && s.started());
  const auto rs = s.wait_for(90.0);
  ASSERT_TRUE(rs.has_value()) << "calib-sim did not finish\n" << s.log();
  EXPECT_EQ(*rs, 6) << s.log();
  EXPECT_NE(s.log().find("acks of this run came from a second writer"), std::string::npos) << s.log();
  const auto rm = m.wait_for(40.0);
  ASSERT_TRUE(rm.has_value()) << m.log();
  EXPECT_EQ(*rm, 3) << m.log();
  const nlohmann::json summary = read_json(out_ / "monitor" / "summary.json");
  EXPECT_EQ(summary["ambiguous"], true) << summary.dump(2);
  const auto r1 = t1.wait_for(20.0);
  const auto r2 = t2.wait_for(20.0);
  ASSERT_TRUE(r1.has_value() && r2.has_value()) << t1.log() << t2.log();
  EXPECT_TRUE(*r1 == 0 || *r2 == 0) << "neither task finished the run\n" << t1.log() << t2.log();
}


// Warm restart (docs/reliability.md): calib-task killed with SIGKILL at a
// point of the run (its CALIB_TASK_CRASH_AT hook) and started again on the
// same checkpoint. calib-sim waits for the dead task's lease to expire, takes
// the new task's RESUMED ack and replays from the tick after the checkpoint;
// the final estimate and every estimate logged are the uninterrupted in-process
// replay's, bit for bit, none is missing, and the monitor follows the new
// incarnation.
class SilRestart : public SilE2E, public ::testing::WithParamInterface<int> {};

// The tick seq whose step produced the n-th estimate of the reference run.
std::uint32_t tick_of_estimate(std::size_t n) {
  const Reference& ref = reference();
  const double t = ref.replay.history.at(n).tick_s;
  for (std::size_t k = 0; k < ref.run.ticks.size(); ++k) {
    if (ref.run.ticks[k] == t) return static_cast<std::uint32_t>(k + 1);
  }
  return 0;
}

TEST_P(SilRestart, KilledTaskResumesFromItsCheckpointBitIdentical) {
  const Reference& ref = reference();
  ASSERT_GT(ref.replay.history.size(), 20u);
  // 0: on taking the third image's centroids (the run's 3rd batch), before its tick is stepped;
  // 1: after stepping the tick of the 10th estimate, before its checkpoint;
  // 2: after saving the checkpoint of the 20th estimate's tick, before the
  //    estimate went out (the resumed task republishes it).
  const std::uint32_t t10 = tick_of_estimate(9), t20 = tick_of_estimate(19);
  ASSERT_GT(t10, 0u);
  ASSERT_GT(t20, 0u);
  const std::string cases[] = {"centroid:3", std::to_string(t10) + ":stepped", std::to_string(t20) + ":saved"};
  const std::string& crash_at = cases[GetParam()];
  const int domain = 161 + GetParam();
  const std::string checkpoint = (out_ / "task.checkpoint").string();

  Process m = monitor(domain, "monitor", 60.0);
  setenv("CALIB_TASK_CRASH_AT", crash_at.c_str(), 1);
  Process t1({CALIB_TASK_EXE, "--domain", std::to_string(domain), "--checkpoint", checkpoint}, log("task1"));
  unsetenv("CALIB_TASK_CRASH_AT");
  // The ack wait covers the dead task's lease (Cyclone's default, 10 s) and the restart.
  Process s = sim(domain, {"--wait-monitors", "1", "--discovery-timeout-s", "30", "--ack-timeout-s", "40"});
  ASSERT_TRUE(t1.started() && m.started() && s.started());
  const auto r1 = t1.wait_for(60.0);
  ASSERT_TRUE(r1.has_value()) << "calib-task was not killed at " << crash_at << "\n" << t1.log();
  ASSERT_EQ(*r1, 128 + SIGKILL) << t1.log();
  ASSERT_TRUE(fs::exists(checkpoint)) << t1.log();

  Process t2({CALIB_TASK_EXE, "--domain", std::to_string(domain), "--checkpoint", checkpoint}, log("task2"));
  ASSERT_TRUE(t2.started());
  const auto rs = s.wait_for(90.0);
  ASSERT_TRUE(rs.has_value()) << "calib-sim did not finish\n" << s.log();
  EXPECT_EQ(*rs, 0) << s.log();
  EXPECT_NE(s.log().find("1 resume(s) of a restarted task"), std::string::npos) << s.log();
  const auto r2 = t2.wait_for(15.0);
  ASSERT_TRUE(r2.has_value()) << t2.log();
  EXPECT_EQ(*r2, 0) << t2.log();
  EXPECT_NE(t2.log().find("resumed after tick"), std::string::npos) << t2.log();
  const auto rm = m.wait_for(20.0);
  ASSERT_TRUE(rm.has_value()) << m.log();
  EXPECT_EQ(*rm, 0) << m.log();

  const nlohmann::json summary = read_json(out_ / "monitor" / "summary.json");
  ASSERT_FALSE(summary.is_null()) << m.log();
  EXPECT_EQ(summary["ended"], "end_of_run");
  expect_final_matches_replay(summary);
  EXPECT_EQ(summary["writers"]["calib_health"]["incarnations"], 2) << summary.dump(2);
  EXPECT_EQ(summary["ambiguous"], false);
  EXPECT_EQ(summary["health"]["ticks"].get<std::uint32_t>(), ref.replay.health.ticks);
  EXPECT_EQ(summary["health"]["centroid"]["received"].get<std::uint32_t>(), ref.replay.health.centroid.received);
  EXPECT_EQ(summary["health"]["star_tracker"]["received"].get<std::uint32_t>(), ref.replay.health.star_tracker.received);
  EXPECT_EQ(summary["health"]["centroids_applied"].get<std::uint32_t>(), ref.replay.health.centroids_applied);

  // Every estimate logged is the replay's of its seq; a republished one repeats it exactly.
  std::vector<bool> seen(ref.replay.history.size() + 1, false);
  for (const auto& [seq, theta] : read_estimates(out_ / "monitor" / "estimates.csv")) {
    ASSERT_GE(seq, 1u);
    ASSERT_LE(seq, ref.replay.history.size());
    seen[seq] = true;
    const calib::Vec3& want = ref.replay.history[seq - 1].theta_hat;
    for (int i = 0; i < 3; ++i) EXPECT_EQ(bits(theta(i)), bits(want(i))) << "estimate " << seq << " axis " << i;
  }
  for (std::size_t q = 1; q < seen.size(); ++q) EXPECT_TRUE(seen[q]) << "estimate " << q << " missing";
}

// A checkpoint of a run the sim no longer plays (here: one that ended) is not
// resumed: the task says why and plays the new run from a cold start.
TEST_F(SilE2E, CheckpointOfAnotherRunIsNotResumed) {
  const int domain = 164;
  const std::string checkpoint = (out_ / "task.checkpoint").string();
  {
    Process t({CALIB_TASK_EXE, "--domain", std::to_string(domain), "--checkpoint", checkpoint}, log("task1"));
    Process s = sim(domain, {"--discovery-timeout-s", "30"});
    ASSERT_TRUE(t.started() && s.started());
    const auto rs = s.wait_for(90.0);
    ASSERT_TRUE(rs.has_value() && *rs == 0) << s.log();
    const auto rt = t.wait_for(15.0);
    ASSERT_TRUE(rt.has_value() && *rt == 0) << t.log();
  }
  ASSERT_TRUE(fs::exists(checkpoint));
  Process t({CALIB_TASK_EXE, "--domain", std::to_string(domain), "--checkpoint", checkpoint}, log("task2"));
  Process m = monitor(domain, "monitor", 60.0);
  Process s = sim(domain, {"--wait-monitors", "1", "--discovery-timeout-s", "30"});
  const auto rs = s.wait_for(90.0);
  ASSERT_TRUE(rs.has_value()) << s.log();
  EXPECT_EQ(*rs, 0) << s.log();
  const auto rt = t.wait_for(15.0);
  ASSERT_TRUE(rt.has_value() && *rt == 0) << t.log();
  EXPECT_NE(t.log().find("not resumed: the sim plays another run"), std::string::npos) << t.log();
  const auto rm = m.wait_for(20.0);
  ASSERT_TRUE(rm.has_value() && *rm == 0) << m.log();
  expect_final_matches_replay(read_json(out_ / "monitor" / "summary.json"));
}

// A task restarted after its run ended, while the sim still offers that run's
// configuration (transient-local, --linger-s): it does not configure the run again.
TEST_F(SilE2E, EndedRunIsNotConfiguredAgainAfterARestart) {
  const int domain = 167;
  const std::string checkpoint = (out_ / "task.checkpoint").string();
  Process t1({CALIB_TASK_EXE, "--domain", std::to_string(domain), "--checkpoint", checkpoint}, log("task1"));
  Process s = sim(domain, {"--discovery-timeout-s", "30", "--linger-s", "20"});
  const auto r1 = t1.wait_for(90.0);
  ASSERT_TRUE(r1.has_value() && *r1 == 0) << t1.log();
  Process t2({CALIB_TASK_EXE, "--domain", std::to_string(domain), "--checkpoint", checkpoint, "--idle-timeout-s", "3"},
             log("task2"));
  const auto r2 = t2.wait_for(30.0);
  ASSERT_TRUE(r2.has_value()) << t2.log();
  EXPECT_EQ(*r2, 3) << t2.log();  // idle timeout: no run to play
  EXPECT_NE(t2.log().find("not resumed: its run had ended"), std::string::npos) << t2.log();
  EXPECT_EQ(t2.log().find("configured:"), std::string::npos) << t2.log();
  s.signal(SIGTERM);
  ASSERT_TRUE(s.wait_for(30.0).has_value()) << s.log();
}

INSTANTIATE_TEST_SUITE_P(CrashPoints, SilRestart, ::testing::Values(0, 1, 2),
                         [](const ::testing::TestParamInfo<int>& i) {
                           return std::string(i.param == 0 ? "ImageStaged" : i.param == 1 ? "SteppedNotSaved"
                                                                                       : "SavedNotPublished");
                         });

}  // namespace
