// Warm restart of the flight task, in-process (docs/reliability.md "Warm
// restart"): the state image taken at any point of a Table 3 run and restored
// into another task - one that was running a different variant, so a field the
// image forgot would keep that variant's value - continues the run bit for bit.
// The process-level test (kill -9 of calib-task) is tests/e2e.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "calib/ground/onboard_replay.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/playback.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"
#include "calib/task/onboard_tuning.hpp"
#include "calib/task/state_archive.hpp"

namespace calib {
namespace {

struct Table3Run {
  sim::ScenarioConfig cfg = sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/table3.toml");
  sim::Simulator simulator{cfg};
  sim::VariantData v = simulator.run_variant(0);
  sim::VariantData other = simulator.run_variant(1);
  TaskConfig config = ground::task_config_for(
      v, make_onboard_config(sim::sensor_noise(cfg), v.camera_model, v.C_EK_model), sim::sensor_noise(cfg));
  std::vector<double> ticks = sim::rig_tick_times(v, config.max_wait_s);
};

const Table3Run& table3() {
  static const Table3Run run;
  return run;
}

std::unique_ptr<CalibrationTask> started_task(const sim::VariantData& v, const TaskConfig& config) {
  auto task = std::make_unique<CalibrationTask>();
  EXPECT_EQ(task->init(config), Status::kOk);
  EXPECT_EQ(task->load_catalogue(v.catalogue.data(), static_cast<int>(v.catalogue.size())), Status::kOk);
  return task;
}

// The image of a task's state, as the checkpoint file holds it.
std::vector<std::uint8_t> image_of(const CalibrationTask& task) {
  std::vector<std::uint8_t> image(task.state_size());
  EXPECT_EQ(task.save_state(image.data(), image.size()), image.size());
  return image;
}

// Where two images first differ, as a message (empty when they are equal).
std::string difference(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b) {
  if (a.size() != b.size()) return "sizes " + std::to_string(a.size()) + " and " + std::to_string(b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] != b[i]) return "first difference at byte " + std::to_string(i) + " of " + std::to_string(a.size());
  }
  return {};
}

// Plays ticks [from, to) of v into task, in the rig's order (ground::replay_task's loop).
void play(CalibrationTask& task, const sim::VariantData& v, const std::vector<double>& ticks, std::size_t from,
          std::size_t to, sim::PlaybackCursor& cursor) {
  const TaskSink sink{task};
  for (std::size_t k = from; k < to; ++k) {
    task.begin_tick(ticks[k]);
    sim::deliver_until(v, ticks[k], cursor, sink);
    task.step(ticks[k]);
  }
}

// The task after the whole run, never interrupted.
std::unique_ptr<CalibrationTask> uninterrupted_run(const Table3Run& r) {
  auto task = started_task(r.v, r.config);
  sim::PlaybackCursor cursor;
  play(*task, r.v, r.ticks, 0, r.ticks.size(), cursor);
  return task;
}

TEST(WarmRestart, ImageSizeDependsOnlyOnTheCapacities) {
  const Table3Run& r = table3();
  auto fresh = std::make_unique<CalibrationTask>();
  auto configured = started_task(r.v, r.config);
  EXPECT_EQ(fresh->state_size(), configured->state_size());
  EXPECT_GT(fresh->state_size(), 100'000u);
  EXPECT_LE(fresh->state_size(), sizeof(CalibrationTask));  // no padding is written
  // Too small a buffer writes nothing.
  std::vector<std::uint8_t> small(fresh->state_size() - 1);
  EXPECT_EQ(configured->save_state(small.data(), small.size()), 0u);
}

// Restarts at every 7th tick of the run, each time into a task that was
// running another variant: the final state image equals the uninterrupted run's.
void expect_every_7th_tick_resumes(const Table3Run& r, const TaskConfig& config) {
  auto reference = started_task(r.v, config);
  sim::PlaybackCursor reference_cursor;
  play(*reference, r.v, r.ticks, 0, r.ticks.size(), reference_cursor);
  const std::vector<std::uint8_t> final_image = image_of(*reference);
  ASSERT_GT(reference->estimate().accepted, 50u);  // Table 3: 72 markers

  // One pass that snapshots the state after every tick, then restores each snapshot.
  auto live = started_task(r.v, config);
  sim::PlaybackCursor live_cursor;
  auto dirty = started_task(r.other, r.config);
  sim::PlaybackCursor dirty_cursor;
  play(*dirty, r.other, r.ticks, 0, r.ticks.size() / 2, dirty_cursor);
  const std::vector<std::uint8_t> dirty_image = image_of(*dirty);

  int checked = 0;
  for (std::size_t cut = 0; cut < r.ticks.size(); cut += 7) {
    play(*live, r.v, r.ticks, cut == 0 ? 0 : cut - 7, cut, live_cursor);
    const std::vector<std::uint8_t> at_cut = image_of(*live);

    auto resumed = std::make_unique<CalibrationTask>();
    ASSERT_EQ(resumed->restore_state(dirty_image.data(), dirty_image.size()), Status::kOk);
    ASSERT_EQ(resumed->restore_state(at_cut.data(), at_cut.size()), Status::kOk) << "tick " << cut;
    EXPECT_EQ(difference(image_of(*resumed), at_cut), "") << "round trip at tick " << cut;
    sim::PlaybackCursor resumed_cursor = live_cursor;
    play(*resumed, r.v, r.ticks, cut, r.ticks.size(), resumed_cursor);
    EXPECT_EQ(difference(image_of(*resumed), final_image), "") << "restart at tick " << cut;
    ++checked;
  }
  EXPECT_GT(checked, 10);
}

TEST(WarmRestart, EveryTickOfATable3RunResumesBitIdentical) { expect_every_7th_tick_resumes(table3(), table3().config); }

// The same with the motion states and the random walk on (docs/tracking.md
// section 2): their tuning and the observer with every state in use are in the image, and
// the dirty task runs without them, so a field the image forgot would show.
TEST(WarmRestart, WithMotionStatesEveryTickResumesBitIdentical) {
  TaskConfig config = table3().config;
  config.onboard.motion = MotionModel{5880.0, 0.0, 2, 10.0 * kRadPerArcsec, 10.0 * kRadPerArcsec / 86400.0};
  config.onboard.theta_random_walk = Vec3::Constant(1e-16);
  expect_every_7th_tick_resumes(table3(), config);
  auto task = started_task(table3().v, config);
  EXPECT_EQ(task->calibrator().observer().used(), kOnboardStates);
}

// A cut in the middle of an image's centroids: half of a tick's samples
// delivered, the image taken, the rest delivered to the restored task.
TEST(WarmRestart, MidTickCutResumesBitIdentical) {
  const Table3Run& r = table3();
  const auto reference = uninterrupted_run(r);
  const std::vector<std::uint8_t> final_image = image_of(*reference);

  // The first tick that carries centroids.
  auto live = started_task(r.v, r.config);
  sim::PlaybackCursor live_cursor;
  std::size_t k = 0;
  for (; k < r.ticks.size(); ++k) {
    sim::PlaybackCursor probe = live_cursor;
    std::vector<MarkerCentroid> centroids;
    sim::deliver_until(r.v, r.ticks[k], probe, [&]<class S>(const S& s) {
      if constexpr (std::is_same_v<S, MarkerCentroid>) centroids.push_back(s);
    });
    if (centroids.size() >= 4) break;
    play(*live, r.v, r.ticks, k, k + 1, live_cursor);
  }
  ASSERT_LT(k, r.ticks.size());
  // Deliver the tick's samples up to half of its centroids, then cut.
  live->begin_tick(r.ticks[k]);
  int centroids_fed = 0;
  sim::PlaybackCursor after = live_cursor;
  std::vector<std::uint8_t> cut_image;
  sim::deliver_until(r.v, r.ticks[k], after, [&]<class S>(const S& s) {
    if (centroids_fed == 2 && cut_image.empty()) cut_image = image_of(*live);
    (void)live->on_input(s);
    if constexpr (std::is_same_v<S, MarkerCentroid>) ++centroids_fed;
  });
  ASSERT_FALSE(cut_image.empty());
  // Resume from the cut: the samples after it, then the rest of the run.
  auto resumed = std::make_unique<CalibrationTask>();
  ASSERT_EQ(resumed->restore_state(cut_image.data(), cut_image.size()), Status::kOk);
  int seen = 0;
  bool past_cut = false;
  sim::deliver_until(r.v, r.ticks[k], live_cursor, [&]<class S>(const S& s) {
    if (past_cut) (void)resumed->on_input(s);
    if constexpr (std::is_same_v<S, MarkerCentroid>) past_cut = past_cut || ++seen == 2;
  });
  resumed->step(r.ticks[k]);
  play(*resumed, r.v, r.ticks, k + 1, r.ticks.size(), live_cursor);
  EXPECT_EQ(difference(image_of(*resumed), final_image), "");
}

TEST(WarmRestart, RefusedImagesLeaveTheTaskUninitialised) {
  const Table3Run& r = table3();
  auto task = started_task(r.v, r.config);
  sim::PlaybackCursor cursor;
  play(*task, r.v, r.ticks, 0, r.ticks.size() / 3, cursor);
  std::vector<std::uint8_t> image = image_of(*task);

  auto target = started_task(r.v, r.config);
  // Too short, too long, no image.
  EXPECT_EQ(target->restore_state(image.data(), image.size() - 1), Status::kBadParameter);
  EXPECT_EQ(target->state(), TaskState::kUninitialised);
  std::vector<std::uint8_t> longer = image;
  longer.push_back(0);
  EXPECT_EQ(target->restore_state(longer.data(), longer.size()), Status::kBadParameter);
  EXPECT_EQ(target->restore_state(nullptr, image.size()), Status::kBadParameter);
  StarTrackerSample st{};
  EXPECT_EQ(target->on_input(st), TaskRejectReason::kNotInitialised);

  ASSERT_EQ(target->restore_state(image.data(), image.size()), Status::kOk);
  EXPECT_EQ(target->state(), TaskState::kRunning);
  // TaskHealth is the last field of the image and TaskState its first byte: a
  // state that is not one of the three is refused.
  StateWriter health_size(nullptr, 0);
  health_size(task->health());
  std::vector<std::uint8_t> bad_state = image;
  bad_state[image.size() - health_size.size()] = 0x7f;
  EXPECT_EQ(target->restore_state(bad_state.data(), bad_state.size()), Status::kBadParameter);
  EXPECT_EQ(target->state(), TaskState::kUninitialised);
  // The task's flag initialised_ follows its config_ and calibrator_: a 2 there is refused.
  StateWriter prefix(nullptr, 0);
  prefix(task->config(), task->calibrator());
  std::vector<std::uint8_t> bad_flag = image;
  bad_flag[prefix.size()] = 2;
  EXPECT_EQ(target->restore_state(bad_flag.data(), bad_flag.size()), Status::kBadParameter);
}

}  // namespace
}  // namespace calib
