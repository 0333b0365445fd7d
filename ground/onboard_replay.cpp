#include "calib/ground/onboard_replay.hpp"

#include <memory>
#include <stdexcept>
#include <string>

#include "calib/sim/playback.hpp"

namespace calib::ground {

TaskConfig task_config_for(const sim::VariantData& v, const OnboardConfig& onboard, const SensorNoise& noise) {
  TaskConfig c;
  c.onboard = onboard;
  c.pair_check.noise = pair_angle_noise(noise);
  c.eop = v.eop;
  c.num_trackers = v.n_trackers;
  return c;
}

ReplayResult replay_task(const sim::VariantData& v, const TaskConfig& config, bool keep_history) {
  // ~150 kB of fixed buffers: on the heap here, not on a worker thread's stack.
  auto task = std::make_unique<CalibrationTask>();
  Status s = task->init(config);
  if (s != Status::kOk) throw std::runtime_error(std::string("task init: ") + to_string(s));
  s = task->load_catalogue(v.catalogue.data(), static_cast<int>(v.catalogue.size()));
  if (s != Status::kOk) throw std::runtime_error(std::string("task catalogue: ") + to_string(s));

  ReplayResult out;
  sim::PlaybackCursor cursor;
  const TaskSink sink{*task};
  for (const double tick : sim::rig_tick_times(v, config.max_wait_s)) {
    task->begin_tick(tick);
    sim::deliver_until(v, tick, cursor, sink);
    task->step(tick);
    if (keep_history && task->has_new_estimate()) out.history.push_back(task->estimate());
  }
  out.estimate = task->estimate();
  out.health = task->health();
  return out;
}

TaskConfig task_config_for(const sim::DataSet& d) {
  return make_task_config(d.noise, d.v.camera_model, d.v.C_EK_model, d.v.eop, d.v.n_trackers, d.onboard);
}

ReplayResult replay_task(const sim::DataSet& d, bool keep_history) {
  return replay_task(d.v, task_config_for(d), keep_history);
}

}  // namespace calib::ground
