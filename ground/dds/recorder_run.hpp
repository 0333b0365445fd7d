#pragma once
// What `calib-ground record` keeps of one rig run, and how the run becomes a
// data set of docs/data-format.md ("Recording a rig run"). No DDS entity here:
// samples come in as taken (the message and its writer's publication handle),
// so tests feed it directly and the recorder's loop (recorder.cpp) only drains
// readers into it.
//
// The run is the one of the first calib_config taken. Its samples are kept by
// per-topic seq; what is not written, and why, is counted per topic
// (NotWritten). The run has ended when its last tick (SimTick.last), every
// sample that tick announces (DDS keeps one writer's samples in order, so once
// the last announced seq is here nothing earlier is still coming), its config
// and its catalogue have arrived, and, for a moving truth, every exposure
// truth its calib_truth announces (they become truth_theta.csv).
//
// A recording must replay as the live run, bit for bit, so finish() refuses
// (says why, writes nothing) a run that a data set cannot carry: samples of
// two runs or from two writers of a topic, a seq repeated with other content,
// lost samples, a config calib-task refuses or with a gate the format cannot
// carry, a catalogue of another size than the config says, and ticks other
// than those calib-sim --replay derives from the samples (the format has no
// ticks). write_and_verify() then writes with the one data-set writer and
// reads the folder back with the one reader: a sample the format cannot hold
// (a non-unit quaternion, time going backwards, ...) is refused there, by the
// reader's own checks, with its file:line:column.
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <dds/dds.h>
#include "calib_topics.h"
#include "calib/sim/dataset.hpp"

namespace calib::ground {

// Why a sample that was taken is not written.
enum class NotWritten : std::uint8_t {
  kOtherRun,       // another run_id than the run's config: two runs mixed (refused)
  kForeignWriter,  // a second writer of the topic: which one calib-task took cannot be told (refused)
  kConflict,       // a seq taken before (config, catalogue, truth: a second sample) with other content (refused)
  kRepeat,         // a seq taken before, bit for bit the same: resent after a task restart (not refused)
  kCount
};
inline constexpr int kNotWrittenCount = static_cast<int>(NotWritten::kCount);
const char* to_string(NotWritten r);
// Only a repeat leaves the recording faithful.
constexpr bool refuses(NotWritten r) { return r != NotWritten::kRepeat; }

// One topic of the run: its samples by key (seq; 0 for config, catalogue,
// truth), the writer they came from, and what was not written.
template <class Msg>
struct RecordedStream {
  dds_instance_handle_t writer{0};
  std::map<std::uint32_t, Msg> rows;
  std::array<std::size_t, kNotWrittenCount> not_written{};
  std::vector<std::pair<Msg, dds_instance_handle_t>> pending;  // taken before the run's config
};

class RunRecording {
 public:
  // A sample as taken from its reader.
  void take(const calib_msg_CalibrationConfig& m, dds_instance_handle_t writer);
  void take(const calib_msg_MarkerCatalogue& m, dds_instance_handle_t writer);
  void take(const calib_msg_Truth& m, dds_instance_handle_t writer);
  void take(const calib_msg_ExposureTruth& m, dds_instance_handle_t writer);
  void take(const calib_msg_StarTrackerAttitude& m, dds_instance_handle_t writer);
  void take(const calib_msg_GpsFix& m, dds_instance_handle_t writer);
  void take(const calib_msg_CentroidBatch& m, dds_instance_handle_t writer);
  void take(const calib_msg_SimTick& m, dds_instance_handle_t writer);

  [[nodiscard]] std::uint32_t run_id() const { return run_; }  // 0 until a config was taken
  [[nodiscard]] bool ended() const;
  [[nodiscard]] bool has_truth() const;
  [[nodiscard]] std::size_t tick_count() const { return stream<calib_msg_SimTick>().rows.size(); }
  // What ended() still waits for ("" once ended).
  [[nodiscard]] std::string missing() const;

  struct Result {
    std::vector<std::string> refusals;  // empty: `set` is the run
    sim::DataSet set;
  };
  // The run as a data set, or why it cannot be one. `origin` ends the
  // description (who recorded it, where).
  [[nodiscard]] Result finish(const std::string& origin) const;

  // Per topic (DDS name), the samples taken, written (`written`: the run was
  // recorded) and not written with the reason: one line per topic.
  [[nodiscard]] std::string report(bool written) const;
  [[nodiscard]] std::size_t not_written(const char* topic, NotWritten r) const;

 private:
  template <class Msg>
  RecordedStream<Msg>& stream() {
    return std::get<RecordedStream<Msg>>(streams_);
  }
  template <class Msg>
  const RecordedStream<Msg>& stream() const {
    return std::get<RecordedStream<Msg>>(streams_);
  }
  template <class Msg>
  void take_sample(const Msg& m, dds_instance_handle_t writer);
  template <class Msg>
  void classify(const Msg& m, dds_instance_handle_t writer);
  template <class Msg>
  void flush_pending(RecordedStream<Msg>& s);
  [[nodiscard]] const calib_msg_SimTick* last_tick() const;  // the run's tick with `last`, or null
  void check_streams(std::vector<std::string>& refusals) const;
  void check_setup(std::vector<std::string>& refusals) const;
  void check_ticks(const sim::DataSet& set, std::vector<std::string>& refusals) const;
  [[nodiscard]] sim::DataSet build(const std::string& origin) const;

  bool adopted_{false};  // a config was taken: run_ is the run
  std::uint32_t run_{0};
  std::set<std::uint32_t> other_runs_;
  std::tuple<RecordedStream<calib_msg_CalibrationConfig>, RecordedStream<calib_msg_MarkerCatalogue>,
             RecordedStream<calib_msg_Truth>, RecordedStream<calib_msg_ExposureTruth>,
             RecordedStream<calib_msg_StarTrackerAttitude>,
             RecordedStream<calib_msg_GpsFix>, RecordedStream<calib_msg_CentroidBatch>,
             RecordedStream<calib_msg_SimTick>>
      streams_;
};

// Writes `set` into `dir` with the data-set writer (sim::write_dataset),
// reads the folder back (sim::read_dataset) and checks that it reads as
// `set`, every double bit for bit. "" when written; otherwise why not, and
// the folder's manifest is removed (the CSVs stay, for inspection), so that
// nothing plays a refused recording.
std::string write_and_verify(const sim::DataSet& set, const std::string& dir);

}  // namespace calib::ground
