// calib-ground record (docs/data-format.md "Recording a rig run").
//
// Recording.*: the recorder's logic (RunRecording) fed in-process with what
// calib-sim publishes for the Table 3 run: the recording is the variant bit
// for bit and replays to its estimates; every refusal, with what it counts.
// RecordE2E.*: the processes over loopback DDS (the repository's config,
// domains 194, 195, 198, 228, 229, a discovery tag per test): a live run recorded and
// replayed by calib-sim --replay gives the same estimates, every field; a
// recording solves; calib-sim --wait-recorders waits for the recorder; a
// moving truth is recorded and the monitor scores the live track against it,
// across a task restart too.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "calib/dds/convert.hpp"
#include "calib/dds/environment.hpp"
#include "calib/dds/inputs.hpp"
#include "calib/ground/dds/recorder_run.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/ground/tracking_score.hpp"
#include "calib/sim/dataset.hpp"
#include "calib/sim/dds/sil_run.hpp"
#include "calib/sim/playback.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "process.hpp"

using calib::ground::NotWritten;
using calib::ground::RunRecording;
using calib::test::Process;
namespace fs = std::filesystem;

namespace {

constexpr std::uint32_t kRun = 0x5eed0001;
constexpr dds_instance_handle_t kSimWriter = 7;

const calib::sil::SilRun& table3() {
  static const calib::sil::SilRun run = calib::sil::make_sil_run(calib::sil::SilOptions{});
  return run;
}

// campaign_smoke.toml (2 revolutions, 120 images): theta moves.
std::string campaign_smoke_path() {
  return (fs::path(calib::sil::default_scenario_path()).parent_path() / "campaign_smoke.toml").string();
}
const calib::sil::SilRun& campaign_smoke() {
  static const calib::sil::SilRun run = [] {
    calib::sil::SilOptions o;
    o.scenario_path = campaign_smoke_path();
    return calib::sil::make_sil_run(o);
  }();
  return run;
}

// The same exposures, every double bit for bit.
void expect_same_truth(const std::vector<calib::sim::ExposureTheta>& got,
                       const std::vector<calib::sim::ExposureTheta>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].image_id, want[i].image_id) << "exposure " << i;
    EXPECT_EQ(std::memcmp(&got[i].t_s, &want[i].t_s, sizeof(double)), 0) << "exposure " << i;
    EXPECT_EQ(std::memcmp(got[i].theta.data(), want[i].theta.data(), 3 * sizeof(double)), 0) << "exposure " << i;
  }
}

// The bytes of a value's declared fields (state_fields): equal bytes, equal doubles bit for bit.
struct Bytes {
  std::string b;
  template <class... F>
  void operator()(const F&... f) {
    (b.append(reinterpret_cast<const char*>(&f), sizeof f), ...);
  }
};
template <class T>
std::string bytes(const T& x) {
  Bytes out;
  T::state_fields(out, x);
  return out.b;
}
template <class T>
void expect_same_rows(const std::vector<T>& got, const std::vector<T>& want, const char* what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(bytes(got[i]), bytes(want[i])) << what << " row " << i;
}

// What calib-sim publishes for a run, as independent reference: config,
// catalogue and truth, then per tick the samples sim::deliver_until gives,
// each topic numbered 1, 2, ... (a tick's centroids in batches), and the
// SimTick with the cumulative counts.
struct Published {
  calib_msg_CalibrationConfig config{};
  std::unique_ptr<calib_msg_MarkerCatalogue> catalogue = std::make_unique<calib_msg_MarkerCatalogue>();
  calib_msg_Truth truth{};
  std::vector<calib_msg_ExposureTruth> exposure_truths;  // a moving truth's
  std::vector<calib_msg_StarTrackerAttitude> star_tracker;
  std::vector<calib_msg_GpsFix> gps;
  std::vector<calib_msg_CentroidBatch> centroids;
  std::vector<calib_msg_SimTick> ticks;
};

Published publish(const calib::sil::SilRun& run, std::uint32_t run_id) {
  Published p;
  calib::dds::to_msg(run.setup, run_id, run.cfg.name.c_str(), p.config);
  EXPECT_EQ(calib::dds::to_msg(run.v.catalogue.data(), static_cast<int>(run.v.catalogue.size()), run_id, *p.catalogue),
            calib::Status::kOk);
  p.truth.run_id = run_id;
  p.truth.seed = run.seed;
  p.truth.variant = run.v.k;
  p.truth.n_trackers = static_cast<std::uint32_t>(run.v.n_trackers);
  calib::dds::vec3_to(run.v.truth.theta, p.truth.theta_true);
  calib::dds::mat3_to(run.v.truth.C_EK, p.truth.C_EK_true);
  p.truth.focal_length_true = run.v.truth.focal_length_m;
  p.truth.exposure_truths = static_cast<std::uint32_t>(run.truth_theta.size());
  for (const calib::sim::ExposureTheta& e : run.truth_theta) {
    calib_msg_ExposureTruth m{};
    m.run_id = run_id;
    m.seq = static_cast<std::uint32_t>(p.exposure_truths.size() + 1);
    m.image_id = e.image_id;
    m.t = e.t_s;
    calib::dds::vec3_to(e.theta, m.theta_true);
    p.exposure_truths.push_back(m);
  }
  calib::sim::PlaybackCursor cursor;
  for (std::size_t k = 0; k < run.ticks.size(); ++k) {
    std::vector<calib::MarkerCentroid> tick_centroids;
    calib::sim::deliver_until(run.v, run.ticks[k], cursor, [&]<class S>(const S& x) {
      if constexpr (std::is_same_v<S, calib::MarkerCentroid>) {
        tick_centroids.push_back(x);
      } else {
        calib::dds::MsgOf<S> m{};
        auto& out = [&]() -> std::vector<calib::dds::MsgOf<S>>& {
          if constexpr (std::is_same_v<S, calib::StarTrackerSample>) return p.star_tracker;
          else return p.gps;
        }();
        calib::dds::to_msg(x, run_id, static_cast<std::uint32_t>(out.size() + 1), m);
        out.push_back(m);
      }
    });
    // The tick's centroids in batches of MAX_BATCH_CENTROIDS, the last one partial.
    for (std::size_t i = 0; i < tick_centroids.size(); i += calib_msg_MAX_BATCH_CENTROIDS) {
      calib_msg_CentroidBatch b{};
      b.run_id = run_id;
      b.seq = static_cast<std::uint32_t>(p.centroids.size() + 1);
      for (std::size_t j = i; j < tick_centroids.size() && b.count < calib_msg_MAX_BATCH_CENTROIDS; ++j) {
        calib::dds::to_msg(tick_centroids[j], b.centroids[b.count++]);
      }
      p.centroids.push_back(b);
    }
    calib_msg_SimTick t{};
    t.run_id = run_id;
    t.seq = static_cast<std::uint32_t>(k + 1);
    t.t = run.ticks[k];
    t.n_star_tracker = static_cast<std::uint32_t>(p.star_tracker.size());
    t.n_gps = static_cast<std::uint32_t>(p.gps.size());
    t.n_centroid_batch = static_cast<std::uint32_t>(p.centroids.size());
    t.last = k + 1 == run.ticks.size();
    p.ticks.push_back(t);
  }
  return p;
}

// Fed topic by topic, the run set-up last (no order across topics is promised).
void feed(RunRecording& r, const Published& p, dds_instance_handle_t writer = kSimWriter) {
  for (const auto& t : p.ticks) r.take(t, writer);
  for (const auto& m : p.star_tracker) r.take(m, writer);
  for (const auto& m : p.gps) r.take(m, writer);
  for (const auto& m : p.centroids) r.take(m, writer);
  for (const auto& m : p.exposure_truths) r.take(m, writer);
  r.take(p.truth, writer);
  r.take(*p.catalogue, writer);
  r.take(p.config, writer);
}

bool mentions(const std::vector<std::string>& lines, const std::string& what) {
  for (const auto& l : lines) {
    if (l.find(what) != std::string::npos) return true;
  }
  return false;
}
std::string joined(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}

class Recording : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(CALIB_E2E_OUT_DIR) / "recording" / ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
  }
  // The run's refusals after feeding `p` and then `extra`.
  static std::vector<std::string> refusals(const Published& p, const std::function<void(RunRecording&)>& extra = {}) {
    RunRecording r;
    feed(r, p);
    if (extra) extra(r);
    EXPECT_TRUE(r.ended()) << r.missing();
    return r.finish("test").refusals;
  }
  fs::path dir_;
};

TEST_F(Recording, WholeRunIsTheVariantBitForBitAndReplaysToItsEstimates) {
  const calib::sil::SilRun& run = table3();
  const Published p = publish(run, kRun);
  RunRecording r;
  for (const auto& t : p.ticks) r.take(t, kSimWriter);
  EXPECT_FALSE(r.ended());
  EXPECT_NE(r.missing().find("calib_config"), std::string::npos) << r.missing();
  feed(r, p);
  ASSERT_TRUE(r.ended()) << r.missing();
  EXPECT_EQ(r.run_id(), kRun);
  EXPECT_EQ(r.not_written("calib_sim_tick", NotWritten::kRepeat), p.ticks.size()) << "the ticks were fed twice";
  const RunRecording::Result res = r.finish("test");
  ASSERT_TRUE(res.refusals.empty()) << joined(res.refusals);
  EXPECT_EQ(r.tick_count(), run.ticks.size());
  ASSERT_EQ(calib::ground::write_and_verify(res.set, dir_.string()), "");

  const calib::sim::DataSet d = calib::sim::read_dataset(dir_.string());
  expect_same_rows(d.v.star_tracker, run.v.star_tracker, "star tracker");
  expect_same_rows(d.v.gps, run.v.gps, "gps");
  expect_same_rows(d.v.centroids, run.v.centroids, "centroids");
  expect_same_rows(d.v.catalogue, run.v.catalogue, "catalogue");
  EXPECT_EQ(bytes(d.v.eop), bytes(run.v.eop));
  EXPECT_EQ(bytes(d.v.camera_model), bytes(run.v.camera_model));
  ASSERT_TRUE(d.has_truth);
  EXPECT_EQ(std::memcmp(d.v.truth.theta.data(), run.v.truth.theta.data(), 3 * sizeof(double)), 0);
  EXPECT_NE(d.description.find("calib-ground record"), std::string::npos) << d.description;

  // The flight task on the recording gives the live run's estimates (the
  // in-process replay of the variant, which the SIL run equals), every field.
  const calib::OnboardConfig onboard =
      calib::make_onboard_config(calib::sim::sensor_noise(run.cfg), run.v.camera_model, run.v.C_EK_model);
  const auto live = calib::ground::replay_task(run.v, calib::ground::task_config_for(run.v, onboard, calib::sim::sensor_noise(run.cfg)), true);
  const auto replayed = calib::ground::replay_task(d, true);
  ASSERT_GT(live.history.size(), 20u);
  expect_same_rows(replayed.history, live.history, "estimates");

  const std::string report = r.report(true);
  EXPECT_NE(report.find("calib_star_tracker"), std::string::npos) << report;
  EXPECT_NE(report.find(std::to_string(p.ticks.size()) + " repeat"), std::string::npos) << report;
}

TEST_F(Recording, SamplesResentAfterATaskRestartAreCountedNotRefused) {
  const Published p = publish(table3(), kRun);
  RunRecording r;
  feed(r, p);
  // calib-sim resends the samples of the ticks after the resumed one with their first seq.
  for (std::size_t i = 100; i < 110; ++i) r.take(p.star_tracker[i], kSimWriter);
  EXPECT_EQ(r.not_written("calib_star_tracker", NotWritten::kRepeat), 10u);
  EXPECT_TRUE(r.finish("test").refusals.empty());
}

TEST_F(Recording, SameSeqWithOtherContentIsRefused) {
  const Published p = publish(table3(), kRun);
  RunRecording r;
  feed(r, p);
  calib_msg_StarTrackerAttitude forged = p.star_tracker[4];
  forged.q[1] = std::nextafter(forged.q[1], 1.0);
  r.take(forged, kSimWriter);
  EXPECT_EQ(r.not_written("calib_star_tracker", NotWritten::kConflict), 1u);
  EXPECT_EQ(r.not_written("calib_star_tracker", NotWritten::kRepeat), 0u);
  const auto why = r.finish("test").refusals;
  EXPECT_TRUE(mentions(why, "calib_star_tracker: 1 sample(s) repeating a seq")) << joined(why);
}

TEST_F(Recording, TwoRunsMixedAreRefused) {
  const Published p = publish(table3(), kRun);
  calib_msg_GpsFix other = p.gps[3];
  other.run_id = kRun + 1;
  const auto why = refusals(p, [&](RunRecording& r) {
    r.take(other, kSimWriter);
    EXPECT_EQ(r.not_written("calib_gps", NotWritten::kOtherRun), 1u);
  });
  EXPECT_TRUE(mentions(why, "two runs mixed")) << joined(why);
  EXPECT_TRUE(mentions(why, "0x5eed0002")) << joined(why);
}

TEST_F(Recording, ASecondWriterOfATopicIsRefused) {
  const Published p = publish(table3(), kRun);
  const auto why = refusals(p, [&](RunRecording& r) {
    r.take(p.centroids[0], kSimWriter + 1);
    EXPECT_EQ(r.not_written("calib_centroid", NotWritten::kForeignWriter), 1u);
  });
  EXPECT_TRUE(mentions(why, "calib_centroid: 1 sample(s) from a second writer")) << joined(why);
}

TEST_F(Recording, SamplesMissedByALateRecorderAreRefused) {
  Published p = publish(table3(), kRun);
  p.star_tracker.erase(p.star_tracker.begin(), p.star_tracker.begin() + 10);
  const auto why = refusals(p);
  EXPECT_TRUE(mentions(why, "calib_star_tracker: 10 of the " + std::to_string(p.star_tracker.size() + 10) +
                                " samples of the run never arrived (the first: seq 1)"))
      << joined(why);
}

TEST_F(Recording, WithoutItsCatalogueTheRunHasNotEnded) {
  const Published p = publish(table3(), kRun);
  RunRecording r;
  for (const auto& t : p.ticks) r.take(t, kSimWriter);
  for (const auto& m : p.star_tracker) r.take(m, kSimWriter);
  for (const auto& m : p.gps) r.take(m, kSimWriter);
  for (const auto& m : p.centroids) r.take(m, kSimWriter);
  r.take(p.config, kSimWriter);
  EXPECT_FALSE(r.ended());
  EXPECT_EQ(r.missing(), "calib_catalogue");
  const auto why = r.finish("test").refusals;
  EXPECT_TRUE(mentions(why, "the run has not ended: waiting for calib_catalogue")) << joined(why);
  EXPECT_NE(r.report(false).find("written       0"), std::string::npos) << r.report(false);
}

TEST_F(Recording, TheEndWaitsForTheLastAnnouncedSample) {
  const Published p = publish(table3(), kRun);
  RunRecording r;
  r.take(p.config, kSimWriter);
  r.take(*p.catalogue, kSimWriter);
  for (const auto& t : p.ticks) r.take(t, kSimWriter);
  for (const auto& m : p.star_tracker) r.take(m, kSimWriter);
  for (const auto& m : p.gps) r.take(m, kSimWriter);
  for (std::size_t i = 0; i + 1 < p.centroids.size(); ++i) r.take(p.centroids[i], kSimWriter);
  EXPECT_FALSE(r.ended());
  EXPECT_NE(r.missing().find("calib_centroid up to seq " + std::to_string(p.centroids.size())), std::string::npos)
      << r.missing();
  r.take(p.centroids.back(), kSimWriter);
  EXPECT_TRUE(r.ended()) << r.missing();
}

TEST_F(Recording, TicksAReplayWouldNotPlayAreRefused) {
  Published p = publish(table3(), kRun);
  // One star-tracker sample announced a tick later than the replay's schedule delivers it.
  std::size_t k = 0;
  while (k + 1 < p.ticks.size() && p.ticks[k].n_star_tracker == 0) ++k;
  ASSERT_GT(p.ticks[k].n_star_tracker, 0u);
  --p.ticks[k].n_star_tracker;
  const auto why = refusals(p);
  EXPECT_TRUE(mentions(why, "calib_sim_tick seq " + std::to_string(k + 1) + ":")) << joined(why);
  EXPECT_TRUE(mentions(why, "carries no ticks")) << joined(why);

  Published late = publish(table3(), kRun);
  late.ticks[5].t += 0.25;
  EXPECT_TRUE(mentions(refusals(late), "calib_sim_tick seq 6:"));
}

// The run's onboard settings (docs/data-format.md "[onboard]") are recorded
// as they came in the config, and the task on the recording runs them: the
// live run's estimates with them, not the flight defaults'.
TEST_F(Recording, TheRunsOnboardSettingsAreRecordedAndReplayed) {
  calib::sil::SilRun run = table3();
  calib::OnboardSettings& o = run.setup.onboard;
  o.gate_nis = 19.0 / 3.0;
  o.pair_gate = 0.0;
  o.recovery_gated_markers = 6;
  o.theta_random_walk = calib::Vec3(0.5, 0.25, 2.0) * calib::kRadPerArcsec * calib::kRadPerArcsec / 3600.0;
  o.harmonics = calib::kMaxMotionHarmonics;
  o.harmonic_period_s = 5891.5;
  o.harmonic_sigma_rad = 5.0 * calib::kRadPerArcsec;
  o.theta_rate_sigma_rad_per_s = 10.0 * calib::kRadPerArcsec / 86400.0;
  RunRecording r;
  feed(r, publish(run, kRun));
  ASSERT_TRUE(r.ended()) << r.missing();
  const RunRecording::Result res = r.finish("test");
  ASSERT_TRUE(res.refusals.empty()) << joined(res.refusals);
  EXPECT_TRUE(calib::same_bits(res.set.onboard, o));
  ASSERT_EQ(calib::ground::write_and_verify(res.set, dir_.string()), "");
  const calib::sim::DataSet d = calib::sim::read_dataset(dir_.string());
  EXPECT_TRUE(calib::same_bits(d.onboard, o));
  EXPECT_EQ(calib::sim::format_version_for(d), 2);

  const auto live = calib::ground::replay_task(run.v, calib::dds::task_config(run.setup), true);
  const auto replayed = calib::ground::replay_task(d, true);
  ASSERT_GT(live.history.size(), 20u);
  expect_same_rows(replayed.history, live.history, "estimates");
  const auto flight_default = calib::ground::replay_task(table3().v, calib::dds::task_config(table3().setup), true);
  EXPECT_NE(bytes(live.estimate), bytes(flight_default.estimate));  // the settings acted
}

// Issue 12: a moving truth (calib_exposure_truth, one per image) becomes the
// set's truth_theta.csv, the sim's bit for bit; the run has not ended until
// every exposure truth its calib_truth announces is in, and a lost one refuses it.
TEST_F(Recording, AMovingTruthIsRecordedAsThetaAtEachExposure) {
  const calib::sil::SilRun& run = campaign_smoke();
  ASSERT_EQ(run.truth_theta.size(), 120u);
  const Published p = publish(run, kRun);
  RunRecording r;
  feed(r, p);
  ASSERT_TRUE(r.ended()) << r.missing();
  const RunRecording::Result res = r.finish("test");
  ASSERT_TRUE(res.refusals.empty()) << joined(res.refusals);
  expect_same_truth(res.set.truth_theta, run.truth_theta);
  ASSERT_EQ(calib::ground::write_and_verify(res.set, dir_.string()), "");
  const calib::sim::DataSet d = calib::sim::read_dataset(dir_.string());
  expect_same_truth(d.truth_theta, run.truth_theta);
  EXPECT_EQ(calib::sim::format_version_for(d), 2);
  EXPECT_NE(d.description.find("theta moving (at 120 exposures)"), std::string::npos) << d.description;

  Published last_missing = publish(run, kRun);
  last_missing.exposure_truths.pop_back();
  RunRecording waiting;
  feed(waiting, last_missing);
  EXPECT_FALSE(waiting.ended());
  EXPECT_NE(waiting.missing().find("calib_exposure_truth up to seq 120 (the last taken: 119)"), std::string::npos)
      << waiting.missing();

  Published lost = publish(run, kRun);
  lost.exposure_truths.erase(lost.exposure_truths.begin() + 4);
  EXPECT_TRUE(mentions(refusals(lost), "calib_exposure_truth: 1 of the 120 samples of the run never arrived (the "
                                       "first: seq 5)"))
      << joined(refusals(lost));

  Published unannounced = publish(run, kRun);
  unannounced.truth.exposure_truths = 0;
  EXPECT_TRUE(mentions(refusals(unannounced), "calib_exposure_truth: 120 sample(s) with a seq outside 1..0 (the "
                                              "exposure truths the run's calib_truth announces"))
      << joined(refusals(unannounced));

  Published conflict = publish(run, kRun);
  calib_msg_ExposureTruth again = conflict.exposure_truths[9];
  again.theta_true[1] += 1e-9;
  conflict.exposure_truths.push_back(again);
  EXPECT_TRUE(mentions(refusals(conflict), "calib_exposure_truth: 1 sample(s) repeating a seq"))
      << joined(refusals(conflict));
}

TEST_F(Recording, AConfigTheTaskCannotTakeIsRefused) {
  Published count = publish(table3(), kRun);
  ++count.config.catalogue_count;
  EXPECT_TRUE(mentions(refusals(count), "calib_catalogue: " + std::to_string(table3().v.catalogue.size()) +
                                            " entries, calib_config announces"));

  Published focal = publish(table3(), kRun);
  focal.config.focal_length = 100.0;
  EXPECT_TRUE(mentions(refusals(focal), "calib_config: refused by calib-task's checks (focal_length)"))
      << joined(refusals(focal));
}

TEST_F(Recording, ASampleTheFormatCannotHoldIsRefusedByTheReader) {
  Published p = publish(table3(), kRun);
  for (double& q : p.star_tracker[7].q) q *= 1.01;  // calib-task rejects and counts it; the format refuses it
  RunRecording r;
  feed(r, p);
  const RunRecording::Result res = r.finish("test");
  ASSERT_TRUE(res.refusals.empty()) << joined(res.refusals);
  const std::string why = calib::ground::write_and_verify(res.set, dir_.string());
  EXPECT_NE(why.find("star_tracker.csv:"), std::string::npos) << why;
  EXPECT_NE(why.find("not a unit quaternion"), std::string::npos) << why;
  EXPECT_FALSE(fs::exists(dir_ / "manifest.toml")) << "a refused recording is not a data set";
}

// ---------------------------------------------------------------- over DDS

class RecordE2E : public ::testing::Test {
 protected:
  void SetUp() override {
    name_ = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    tag("live");
    calib::dds::ensure_cyclone_config();  // CTest sets CYCLONEDDS_URI; this covers a manual run
    out_ = fs::path(CALIB_E2E_OUT_DIR) / ("record_" + name_);
    fs::remove_all(out_);
    fs::create_directories(out_);
  }
  // Discovery tag: this test's processes (of one phase) see each other and nothing else.
  void tag(const std::string& phase) const {
    const std::string t = "record-" + std::to_string(getpid()) + "-" + name_ + "-" + phase;
    setenv("CALIB_DDS_TAG", t.c_str(), 1);
  }
  std::string log(const std::string& what) const { return (out_ / (what + ".log")).string(); }

  Process task(int domain, const std::string& name) const {
    return Process({CALIB_TASK_EXE, "--domain", std::to_string(domain), "--idle-timeout-s", "60"}, log(name));
  }
  Process monitor(int domain, const std::string& sub) const {
    return Process({CALIB_GROUND_EXE, "monitor", "--domain", std::to_string(domain), "--out", (out_ / sub).string(),
                    "--timeout", "60", "--quiet", "--no-plot"},
                   log(sub));
  }
  Process recorder(int domain) const {
    return Process({CALIB_GROUND_EXE, "record", "--domain", std::to_string(domain), "--out", (out_ / "recorded").string(),
                    "--timeout", "60"},
                   log("record"));
  }
  Process sim(int domain, const std::string& name, std::vector<std::string> extra) const {
    std::vector<std::string> a{CALIB_SIM_EXE, "--domain", std::to_string(domain), "--progress-every", "0",
                               "--discovery-timeout-s", "30"};
    a.insert(a.end(), extra.begin(), extra.end());
    return Process(a, log(name));
  }

  // A live run of `run` (Table 3, variant 0, unless sim_extra names another
  // scenario: task, monitor "live", recorder, sim with `sim_extra`), every
  // process ending by itself with exit 0.
  void record_live_run(int domain, const std::vector<std::string>& sim_extra = {},
                       const calib::sil::SilRun& run = table3()) const {
    Process t = task(domain, "task");
    Process m = monitor(domain, "live");
    Process r = recorder(domain);
    std::vector<std::string> args{"--wait-monitors", "1", "--wait-recorders", "1"};
    args.insert(args.end(), sim_extra.begin(), sim_extra.end());
    Process s = sim(domain, "sim", args);
    ASSERT_TRUE(t.started() && m.started() && r.started() && s.started());
    const auto rs = s.wait_for(90.0);
    ASSERT_TRUE(rs.has_value()) << "calib-sim did not finish\n" << s.log();
    EXPECT_EQ(*rs, 0) << s.log();
    for (Process* p : {&t, &m, &r}) {
      const auto rc = p->wait_for(20.0);
      ASSERT_TRUE(rc.has_value()) << p->log();
      EXPECT_EQ(*rc, 0) << p->log();
    }
    EXPECT_NE(r.log().find("recorded in"), std::string::npos) << r.log();
    EXPECT_NE(r.log().find(std::to_string(run.v.star_tracker.size()) + " star-tracker rows"), std::string::npos)
        << r.log();
  }

  std::string name_;
  fs::path out_;
};

// estimates.csv's rows without their first column (run_id: each run draws its own).
std::vector<std::string> estimate_rows(const fs::path& p) {
  std::ifstream f(p);
  std::vector<std::string> rows;
  std::string line;
  bool header = false;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      header = true;
      continue;
    }
    rows.push_back(line.substr(line.find(',')));
  }
  return rows;
}

// Issue 10, item 6: record -> replay over DDS is the live run, every estimate,
// every field. The live run tracks a moving theta (random walk, harmonic and
// rate states): the replay, given no option, runs them from the set's [onboard].
TEST_F(RecordE2E, RecordedRunReplayedOverDdsGivesTheLiveEstimatesBitForBit) {
  const int domain = 198;
  record_live_run(domain,
                  {"--onboard-rw", "0.5", "0.25", "2", "--onboard-harmonic", "5", "--onboard-harmonic-rate", "10"});
  if (HasFatalFailure()) return;
  const fs::path recorded = out_ / "recorded";
  ASSERT_TRUE(fs::exists(recorded / "manifest.toml"));
  const calib::sim::DataSet set = calib::sim::read_dataset(recorded.string());
  EXPECT_EQ(set.onboard.harmonics, calib::kMaxMotionHarmonics);
  EXPECT_GT(set.onboard.theta_random_walk(2), set.onboard.theta_random_walk(0));

  tag("replay");
  Process t = task(domain, "task_replay");
  Process m = monitor(domain, "replay");
  Process s = sim(domain, "sim_replay", {"--replay", recorded.string(), "--wait-monitors", "1"});
  const auto rs = s.wait_for(90.0);
  ASSERT_TRUE(rs.has_value()) << s.log();
  EXPECT_EQ(*rs, 0) << s.log();
  ASSERT_TRUE(t.wait_for(20.0).has_value()) << t.log();
  const auto rm = m.wait_for(20.0);
  ASSERT_TRUE(rm.has_value()) << m.log();
  EXPECT_EQ(*rm, 0) << m.log();

  // The monitor logs every field of every estimate with %.17g (exact).
  const auto live = estimate_rows(out_ / "live" / "estimates.csv");
  const auto replay = estimate_rows(out_ / "replay" / "estimates.csv");
  ASSERT_GT(live.size(), 20u);
  ASSERT_EQ(replay.size(), live.size());
  for (std::size_t i = 0; i < live.size(); ++i) EXPECT_EQ(replay[i], live[i]) << "estimate row " << i + 1;
}

// Issue 12 over the rig: calib-sim publishes theta at each exposure of a
// moving run; the recording carries it as truth_theta.csv (the sim's, bit for
// bit), and the monitor scores the live track against it as the ground tool
// scores the recording's in-process replay (tracking_score), bit for bit. The
// run's filter has the harmonic states; it tracks better than the constant one.
TEST_F(RecordE2E, AMovingTruthIsRecordedAndTheLiveTrackScored) {
  const calib::sil::SilRun& run = campaign_smoke();
  record_live_run(228,
                  {"--scenario", campaign_smoke_path(), "--onboard-harmonic", "2", "--onboard-rw", "0.2", "0.2", "0.2",
                   "--onboard-harmonic-rate", "10"},
                  run);
  if (HasFatalFailure()) return;
  const calib::sim::DataSet set = calib::sim::read_dataset((out_ / "recorded").string());
  expect_same_truth(set.truth_theta, run.truth_theta);

  const auto score = [&](const calib::sim::DataSet& d) {
    std::vector<calib::ground::TrackedTheta> track;
    for (const calib::CalibrationEstimate& e : calib::ground::replay_task(d, true).history) {
      if (e.accepted > 0) track.push_back(calib::ground::TrackedTheta{e.t_s, 0, e.theta_hat, e.P});
    }
    calib::ground::TrackingStats s;
    calib::ground::add_tracking_errors(track, d.v.C_EK_model, calib::ground::truth_at_exposures(d.truth_theta), s);
    return s;
  };
  const calib::ground::TrackingStats replayed = score(set);
  std::ifstream f(out_ / "live" / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j.at("exposure_truths").at("announced").get<std::size_t>(), run.truth_theta.size());
  EXPECT_EQ(j.at("exposure_truths").at("received").get<std::size_t>(), run.truth_theta.size());
  const nlohmann::json& tracking = j.at("tracking");
  ASSERT_GT(replayed.n, 100);
  EXPECT_EQ(tracking.at("estimates").get<long>(), replayed.n);
  EXPECT_EQ(tracking.at("nees").get<double>(), replayed.nees());
  for (int k = 0; k < 3; ++k) EXPECT_EQ(tracking.at("rms_arcsec").at(k).get<double>(), replayed.rms_arcsec()(k)) << k;
  // track.csv: the live track beside the truth, a row per scored estimate, the last at the last image.
  std::ifstream track_csv(out_ / "live" / "track.csv");
  std::vector<std::string> track_rows;
  for (std::string line; std::getline(track_csv, line);) {
    if (line.rfind("calib-task,", 0) == 0) track_rows.push_back(line);
  }
  ASSERT_EQ(static_cast<long>(track_rows.size()), replayed.n);
  std::vector<double> last_row;
  std::stringstream cells(track_rows.back().substr(track_rows.back().find(',') + 1));
  for (std::string c; std::getline(cells, c, ',');) last_row.push_back(std::stod(c));
  ASSERT_EQ(last_row.size(), 10u);
  EXPECT_EQ(last_row[0], set.truth_theta.back().t_s);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(last_row[1 + k], set.truth_theta.back().theta(k) / calib::kRadPerArcsec) << k;

  // The final error is against theta at the final estimate's exposure, the run's last image.
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(j.at("theta_true_arcsec").at(k).get<double>(), set.truth_theta.back().theta(k) * calib::kArcsecPerRad)
        << k;
  }

  calib::sim::DataSet constant = set;
  constant.onboard = calib::OnboardSettings{};
  const calib::ground::TrackingStats frozen = score(constant);
  for (int k = 0; k < 2; ++k) EXPECT_LT(replayed.rms_arcsec()(k), frozen.rms_arcsec()(k)) << k;
}

// A moving run across a task restart (docs/dds.md "Warm restart"): calib-sim
// replays the ticks after the checkpoint and resends their sensor samples, but
// each exposure truth goes out once, so the recording's truth_theta.csv is the
// sim's bit for bit and the monitor's tracking is the uninterrupted replay's.
TEST_F(RecordE2E, AMovingRunRecordedAcrossATaskRestartKeepsEachExposureTruthOnce) {
  const calib::sil::SilRun& run = campaign_smoke();
  const auto uninterrupted = calib::ground::replay_task(run.v, calib::dds::task_config(run.setup), true);
  ASSERT_GT(uninterrupted.history.size(), 60u);
  const double t_crash = uninterrupted.history[59].tick_s;  // the tick of the 60th estimate, before its checkpoint
  std::size_t k = 0;
  while (k < run.ticks.size() && run.ticks[k] != t_crash) ++k;
  ASSERT_LT(k, run.ticks.size());
  const int domain = 229;
  const std::string checkpoint = (out_ / "task.checkpoint").string();

  Process m = monitor(domain, "live");
  Process r = recorder(domain);
  setenv("CALIB_TASK_CRASH_AT", (std::to_string(k + 1) + ":stepped").c_str(), 1);
  Process t1({CALIB_TASK_EXE, "--domain", std::to_string(domain), "--checkpoint", checkpoint}, log("task1"));
  unsetenv("CALIB_TASK_CRASH_AT");
  // The ack wait covers the dead task's lease (Cyclone's default, 10 s) and the restart.
  Process s = sim(domain, "sim", {"--scenario", campaign_smoke_path(), "--wait-monitors", "1", "--wait-recorders", "1",
                                  "--ack-timeout-s", "40"});
  ASSERT_TRUE(m.started() && r.started() && t1.started() && s.started());
  const auto r1 = t1.wait_for(60.0);
  ASSERT_TRUE(r1.has_value()) << t1.log();
  ASSERT_EQ(*r1, 128 + SIGKILL) << t1.log();
  Process t2({CALIB_TASK_EXE, "--domain", std::to_string(domain), "--checkpoint", checkpoint}, log("task2"));
  ASSERT_TRUE(t2.started());
  const auto rs = s.wait_for(90.0);
  ASSERT_TRUE(rs.has_value()) << s.log();
  EXPECT_EQ(*rs, 0) << s.log();
  EXPECT_NE(s.log().find("1 resume(s) of a restarted task"), std::string::npos) << s.log();
  for (Process* p : {&t2, &m, &r}) {
    const auto rc = p->wait_for(20.0);
    ASSERT_TRUE(rc.has_value()) << p->log();
    EXPECT_EQ(*rc, 0) << p->log();
  }
  EXPECT_NE(r.log().find("repeat"), std::string::npos) << "no sensor sample resent?\n" << r.log();
  EXPECT_NE(r.log().find("calib_exposure_truth taken     120  written     120\n"), std::string::npos) << r.log();

  const calib::sim::DataSet set = calib::sim::read_dataset((out_ / "recorded").string());
  expect_same_truth(set.truth_theta, run.truth_theta);
  std::vector<calib::ground::TrackedTheta> track;
  for (const calib::CalibrationEstimate& e : uninterrupted.history) {
    if (e.accepted > 0) track.push_back(calib::ground::TrackedTheta{e.t_s, 0, e.theta_hat, e.P});
  }
  calib::ground::TrackingStats want;
  calib::ground::add_tracking_errors(track, run.v.C_EK_model, calib::ground::truth_at_exposures(run.truth_theta), want);
  std::ifstream f(out_ / "live" / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j.at("exposure_truths").at("received").get<std::size_t>(), run.truth_theta.size());
  EXPECT_EQ(j.at("tracking").at("estimates").get<long>(), want.n);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(j.at("tracking").at("rms_arcsec").at(i).get<double>(), want.rms_arcsec()(i)) << i;
}

TEST_F(RecordE2E, RecordedSetSolves) {
  record_live_run(195);
  if (HasFatalFailure()) return;
  Process solve({CALIB_GROUND_EXE, "solve", (out_ / "recorded").string(), "--out", (out_ / "solved").string(),
                 "--no-plot"},
                log("solve"));
  const auto rc = solve.wait_for(120.0);
  ASSERT_TRUE(rc.has_value()) << solve.log();
  EXPECT_EQ(*rc, 0) << solve.log();
  EXPECT_NE(solve.log().find("lsq_iterated"), std::string::npos) << solve.log();
  EXPECT_TRUE(fs::exists(out_ / "solved.json"));
}

// calib-sim --wait-recorders 1 does not play before a recorder has matched its writers.
TEST_F(RecordE2E, SimWaitsForTheRecorder) {
  const int domain = 194;
  Process t = task(domain, "task");
  Process s({CALIB_SIM_EXE, "--domain", std::to_string(domain), "--progress-every", "0", "--discovery-timeout-s", "3",
             "--wait-recorders", "1"},
            log("sim"));
  const auto rs = s.wait_for(60.0);
  ASSERT_TRUE(rs.has_value()) << s.log();
  EXPECT_EQ(*rs, 3) << s.log();
  EXPECT_NE(s.log().find("writers matched: no (readers wanted per writer: 2"), std::string::npos) << s.log();
  t.signal(SIGTERM);
  ASSERT_TRUE(t.wait_for(10.0).has_value()) << t.log();
}

}  // namespace
