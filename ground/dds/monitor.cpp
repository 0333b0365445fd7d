#include "calib/ground/dds/monitor.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "calib/core/rotations.hpp"
#include "calib/core/scoring.hpp"
#include "calib/dds/convert.hpp"
#include "calib/dds/environment.hpp"
#include "calib/dds/inputs.hpp"
#include "calib/dds/node.hpp"
#include "calib/dds/protocol.hpp"
#include "calib/dds/signals.hpp"
#include "calib/ground/plot.hpp"
#include "calib/ground/provenance.hpp"
#include "calib/ground/report.hpp"
#include "calib/ground/tracking_score.hpp"
#include "calib/task/calibration_task.hpp"

namespace calib::ground {

namespace {

using dds::wall_now;

std::string hexfloat(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%a", v);
  return b;
}

std::string run_hex(std::uint32_t id) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%08x", id);
  return b;
}

class File {
 public:
  explicit File(const std::filesystem::path& p) : f_(std::fopen(p.c_str(), "w")) {
    if (f_ == nullptr) throw std::runtime_error("cannot write " + p.string());
  }
  ~File() {
    if (f_ != nullptr) std::fclose(f_);
  }
  File(const File&) = delete;
  File& operator=(const File&) = delete;
  std::FILE* get() const { return f_; }
  void flush() const { std::fflush(f_); }

 private:
  std::FILE* f_;
};

// A bounded string of a sample (not necessarily terminated when full).
template <std::size_t N>
std::string bounded(const char (&s)[N]) {
  return std::string(s, strnlen(s, N));
}

void put_d(std::FILE* f, double v) { std::fprintf(f, ",%.17g", v); }
void put_u(std::FILE* f, unsigned long long v) { std::fprintf(f, ",%llu", v); }

const char* task_state_name(std::uint8_t s) {
  return s <= static_cast<std::uint8_t>(TaskState::kRunning) ? to_string(static_cast<TaskState>(s)) : "unknown";
}
const char* link_state_name(std::uint8_t s) {
  return s < static_cast<std::uint8_t>(dds::LinkState::kCount) ? dds::to_string(static_cast<dds::LinkState>(s))
                                                                : "unknown";
}

// Who writes one of the task's output topics (docs/dds.md "Rogue writers").
// The first writer is the task's. A new writer while the task's is still
// matched is held as a candidate, its samples kept aside: a task restarted
// after a crash starts writing before the dead one's lease has expired. If the
// task's writer goes away (no longer matched) while the candidate is held, the
// candidate is a new incarnation of the task: it takes over and its held
// samples are used. If the task's writer writes again, both are alive - a
// second calib-task or a rogue on the domain: the candidate and every further
// writer are conflicts, their samples are not used and the result is
// ambiguous (exit 3).
class WriterWatch {
 public:
  enum class Source : std::uint8_t { kTask, kNewIncarnation, kHeld, kConflict };

  explicit WriterWatch(const char* topic) : topic_(topic) {}

  // kHeld: keep the sample until promote() or a conflict says what it was.
  // A kTask sample may first turn the candidate into a conflict (conflict_now()).
  Source classify(dds_entity_t reader, dds_instance_handle_t writer, std::uint32_t run) {
    if (task_ == 0 || writer == task_) {
      task_ = writer;
      if (candidate_ != 0) declare_conflict(candidate_, candidate_run_);
      return Source::kTask;
    }
    if (conflicting_.count(writer) > 0) return Source::kConflict;
    if (writer == candidate_) return Source::kHeld;
    if (candidate_ == 0 && !dds::is_matched_publication(reader, task_)) {
      take_over(writer, run);
      return Source::kNewIncarnation;
    }
    if (candidate_ == 0) {
      candidate_ = writer;
      candidate_run_ = run;
      return Source::kHeld;
    }
    declare_conflict(writer, run);
    return Source::kConflict;
  }

  // True once the held candidate has taken over (the task's writer is gone).
  bool promote(dds_entity_t reader) {
    if (candidate_ == 0 || dds::is_matched_publication(reader, task_)) return false;
    const dds_instance_handle_t w = candidate_;
    candidate_ = 0;
    take_over(w, candidate_run_);
    return true;
  }
  // True once after the candidate was found to be a conflict: its held samples are foreign.
  bool conflict_now() { return std::exchange(new_conflict_, false); }

  [[nodiscard]] bool conflict() const { return !conflicting_.empty(); }

  nlohmann::json to_json() const {
    nlohmann::json r = nlohmann::json::array();
    for (const std::uint32_t id : runs_) r.push_back(run_hex(id));
    return {{"second_writers", conflicting_.size()}, {"second_writer_runs", r}, {"incarnations", incarnations_ + 1}};
  }
  // One line of the printed summary, when there is something to say.
  void summarise() const {
    if (!conflict() && incarnations_ == 0) return;
    std::printf("writers of %s: %zu second writer(s) alive beside the task's, %d incarnation(s) of the task\n", topic_,
                conflicting_.size(), incarnations_ + 1);
  }

 private:
  void take_over(dds_instance_handle_t writer, std::uint32_t run) {
    task_ = writer;
    ++incarnations_;
    std::printf("monitor: calib-task restarted: a new writer of %s (run %s) after the previous one went away\n", topic_,
                run_hex(run).c_str());
    std::fflush(stdout);
  }
  void declare_conflict(dds_instance_handle_t writer, std::uint32_t run) {
    if (writer == candidate_) {
      candidate_ = 0;
      new_conflict_ = true;
    }
    conflicting_.insert(writer);
    runs_.insert(run);
    std::fprintf(stderr,
                 "calib-ground monitor: warning: a second writer of %s (run %s) while the first one is alive: a "
                 "second calib-task or a rogue on the domain; its samples are not used, the result is ambiguous "
                 "(exit 3)\n",
                 topic_, run_hex(run).c_str());
  }

  const char* topic_;
  dds_instance_handle_t task_{0};
  dds_instance_handle_t candidate_{0};
  std::uint32_t candidate_run_{0};
  bool new_conflict_{false};
  std::set<dds_instance_handle_t> conflicting_;
  std::set<std::uint32_t> runs_;
  int incarnations_{0};
};

struct EstimateRow {
  std::uint32_t run_id;
  std::uint32_t tick_seq;
  CalibrationEstimate e;
};

class Monitor {
 public:
  // Samples of a candidate writer (WriterWatch), in arrival order.
  template <class Msg>
  using Held = std::vector<std::pair<Msg, dds_instance_handle_t>>;

  explicit Monitor(const MonitorOptions& o) : opt_(o), out_(o.out_dir) {}

  int run() {
    std::filesystem::create_directories(out_);
    est_csv_ = std::make_unique<File>(out_ / "estimates.csv");
    health_csv_ = std::make_unique<File>(out_ / "health.csv");
    truth_csv_ = std::make_unique<File>(out_ / "truth.csv");
    exposure_truth_csv_ = std::make_unique<File>(out_ / "exposure_truth.csv");
    write_headers();
    if (!create()) return 1;
    signals_.start(node_.guard().get());
    started_ = wall_now();
    last_sample_ = started_;
    std::string ended = "timeout";
    double end_seen_at = 0.0;
    for (;;) {
      (void)node_.waitset().wait(DDS_MSECS(100));
      if (signals_.requested()) {
        ended = "signal";
        break;
      }
      take_all();
      const double now = wall_now();
      if (run_complete()) {
        if (end_seen_at == 0.0) end_seen_at = now;
        // The truth of the run is usually here long before; give it a moment if not.
        if (truth_complete() || now - end_seen_at >= opt_.truth_wait_s) {
          ended = "end_of_run";
          break;
        }
      }
      if (now - last_sample_ > opt_.timeout_s) {
        ended = "timeout";
        break;
      }
    }
    signals_.stop();
    // The record again at the end of each log: the wall time of the whole log
    // and the scenario of the run summarised (unknown when the header was written).
    const std::string trailer = csv_comments(provenance(run_source()));
    for (const auto* f : {&est_csv_, &health_csv_, &truth_csv_, &exposure_truth_csv_, &foreign_csv_}) {
      if (*f) {
        std::fputs(trailer.c_str(), (*f)->get());
        (*f)->flush();
      }
    }
    summarise(ended);
    if (ambiguous()) return 3;
    return ended == "timeout" ? 2 : 0;
  }

 private:
  bool create() {
    dds_return_t rc = node_.create(opt_.domain, dds::SecurityIdentity{opt_.security_dir.c_str(), dds::SecurityRole::kMonitor});
    if (!node_.participant().ok()) {
      std::cerr << "calib-ground monitor: cannot create a participant on domain " << opt_.domain << ": "
                << dds_strretcode(rc) << "\n";
      return false;
    }
    if (rc == DDS_RETCODE_OK) {
      rc = dds::create_ports(node_.participant(), r_est_, r_health_, r_truth_, r_exposure_truth_, r_ack_);
    }
    if (rc == DDS_RETCODE_OK) {
      rc = node_.attach({&r_est_.data, &r_health_.data, &r_truth_.data, &r_exposure_truth_.data, &r_ack_.data});
    }
    if (rc != DDS_RETCODE_OK) {
      std::cerr << "calib-ground monitor: DDS entity creation failed: " << dds_strretcode(rc) << "\n";
      return false;
    }
    return true;
  }

  // The scenario of the run being summarised, as far as the sim's truth told it.
  sim::ScenarioSource run_source() const {
    const auto t = truth_.find(run_);
    return sim::ScenarioSource{"", t != truth_.end() ? bounded(t->second.scenario_sha256) : ""};
  }

  void write_headers() {
    const std::string comments = csv_comments(provenance(run_source()));
    for (const auto* f : {&est_csv_, &health_csv_, &truth_csv_, &exposure_truth_csv_}) {
      std::fputs(comments.c_str(), (*f)->get());
    }
    std::FILE* f = est_csv_->get();
    std::fprintf(f, "run_id,seq,tick_seq,t_s,tick_t_s,theta1_rad,theta2_rad,theta3_rad");
    for (int i = 0; i < 3; ++i) std::fprintf(f, ",theta%d_arcsec", i + 1);
    for (int i = 0; i < 3; ++i) std::fprintf(f, ",sigma%d_arcsec", i + 1);
    for (int i = 0; i < 9; ++i) std::fprintf(f, ",P%d%d_rad2", i / 3 + 1, i % 3 + 1);
    for (int i = 0; i < 9; ++i) std::fprintf(f, ",C_EK%d%d", i / 3 + 1, i % 3 + 1);
    std::fprintf(f, ",accepted,rejected,markers_processed\n");

    f = health_csv_->get();
    std::fputs(state_codes().c_str(), f);
    std::fprintf(f, "monitor_time_s,run_id,seq,task_state_code,link_state_code,end_of_run,last_tick_seq,last_tick_t_s,"
                    "wall_since_tick_s,estimate_sequence,ticks,ticks_rejected,ticks_incomplete");
    for_each_input([&]<class S>(std::type_identity<S>) {
      const char* kind = InputTraits<S>::name;
      std::fprintf(f, ",%s_received,%s_accepted,%s_rejected", kind, kind, kind);
      for (int r = 1; r < kTaskRejectReasonCount; ++r) {
        std::fprintf(f, ",%s_rej_%s", kind, to_string(static_cast<TaskRejectReason>(r)));
      }
    });
    std::fprintf(f, ",centroids_applied,centroids_pending,marker_pairs_checked");
    for (int s = 1; s < kStatusCount; ++s) std::fprintf(f, ",core_rej_%s", to_string(static_cast<Status>(s)));
    std::fprintf(f, ",core_unconverged,gps_buffer_fill,catalogue_size");
    for (int r = 1; r < dds::kLinkRejectReasonCount; ++r) {
      std::fprintf(f, ",link_rej_%s", dds::to_string(static_cast<dds::LinkRejectReason>(r)));
    }
    std::fprintf(f, ",input_writers_matched,estimate_readers,gated_runs,recoveries,recovery_readmitted,"
                    "recovery_log_overflow,recovery_abandoned\n");

    f = truth_csv_->get();
    std::fprintf(f, "run_id,scenario,scenario_sha256,seed,variant,n_trackers,theta1_rad,theta2_rad,theta3_rad,theta1_arcsec,"
                    "theta2_arcsec,theta3_arcsec,focal_length_true_m,focal_length_model_m,ticks");
    for (int i = 0; i < 9; ++i) std::fprintf(f, ",C_EK_true%d%d", i / 3 + 1, i % 3 + 1);
    std::fprintf(f, ",exposure_truths\n");
    std::fprintf(exposure_truth_csv_->get(), "run_id,seq,image_id,t_s,theta1_rad,theta2_rad,theta3_rad\n");
  }

  // health.csv's state columns are the enums' numbers; their names, from the same to_string().
  static std::string state_codes() {
    std::string task = "# task_state_code:", link = "# link_state_code:";
    for (int c = 0; c <= static_cast<int>(TaskState::kRunning); ++c) {
      task += (c == 0 ? " " : ", ") + std::to_string(c) + " " + to_string(static_cast<TaskState>(c));
    }
    for (int c = 0; c < static_cast<int>(dds::LinkState::kCount); ++c) {
      link += (c == 0 ? " " : ", ") + std::to_string(c) + " " + dds::to_string(static_cast<dds::LinkState>(c));
    }
    return task + "\n" + link + "\n";
  }

  // When a health sample arrived: seconds since the monitor started (monotonic
  // clock), strictly increasing (a sample in the same clock reading as the
  // previous one gets the next representable time).
  double health_time() {
    double t = wall_now() - started_;
    if (t <= last_health_time_) t = std::nextafter(last_health_time_, HUGE_VAL);
    last_health_time_ = t;
    return t;
  }

  void adopt_run(std::uint32_t id) {
    if (id == 0 || id == run_ || ended_before_join_.count(id) > 0) return;
    runs_seen_.push_back(id);
    if (run_ != 0) std::cout << "monitor: new run " << run_hex(id) << " (previous " << run_hex(run_) << ")\n";
    run_ = id;
    estimates_.clear();
    have_health_ = false;
  }

  void take_all() {
    (void)r_truth_.drain([&](const calib_msg_Truth& m) { on_truth(m); });
    (void)r_exposure_truth_.drain([&](const calib_msg_ExposureTruth& m) { on_exposure_truth(m); });
    const auto estimate = [&](const calib_msg_CalibrationEstimate& m) { on_estimate(m); };
    const auto health = [&](const calib_msg_TaskHealth& m) { on_health(m); };
    const auto ack = [](const calib_msg_TickAck&) {};  // acks only tell who else steps the sim's ticks
    (void)r_est_.drain([&](const calib_msg_CalibrationEstimate& m, const dds_sample_info_t& info) {
      route(est_writers_, held_est_, r_est_.reader.get(), m, info.publication_handle, "calib_estimate", estimate);
    });
    (void)r_health_.drain([&](const calib_msg_TaskHealth& m, const dds_sample_info_t& info) {
      route(health_writers_, held_health_, r_health_.reader.get(), m, info.publication_handle, "calib_health", health);
    });
    (void)r_ack_.drain([&](const calib_msg_TickAck& m, const dds_sample_info_t& info) {
      route(ack_writers_, held_ack_, r_ack_.reader.get(), m, info.publication_handle, "calib_tick_ack", ack);
    });
    settle(est_writers_, held_est_, r_est_.reader.get(), estimate);
    settle(health_writers_, held_health_, r_health_.reader.get(), health);
    settle(ack_writers_, held_ack_, r_ack_.reader.get(), ack);
  }

  // A sample of one of the task's output topics (WriterWatch): used by
  // on_task, held while its writer is a candidate, or (a second writer's)
  // logged to foreign.csv.
  template <class Msg, class OnTask>
  void route(WriterWatch& w, Held<Msg>& held, dds_entity_t reader, const Msg& m, dds_instance_handle_t writer,
             const char* topic, const OnTask& on_task) {
    last_sample_ = wall_now();
    const WriterWatch::Source src = w.classify(reader, writer, m.run_id);
    if (w.conflict_now()) {
      for (const auto& [hm, hw] : held) write_foreign(topic, hw, hm.run_id, hm.seq);
      held.clear();
    }
    switch (src) {
      case WriterWatch::Source::kNewIncarnation:
        if (&w == &health_writers_) have_health_ = false;  // a new process numbers its health from 1
        on_task(m);
        break;
      case WriterWatch::Source::kTask: on_task(m); break;
      case WriterWatch::Source::kHeld: held.emplace_back(m, writer); break;
      case WriterWatch::Source::kConflict: write_foreign(topic, writer, m.run_id, m.seq); break;
    }
  }

  // The held candidate's samples once it has taken over from a task that went away.
  template <class Msg, class OnTask>
  void settle(WriterWatch& w, Held<Msg>& held, dds_entity_t reader, const OnTask& on_task) {
    if (!w.promote(reader)) return;
    if (&w == &health_writers_) have_health_ = false;
    for (const auto& sample : held) on_task(sample.first);
    held.clear();
  }

  void write_foreign(const char* topic, dds_instance_handle_t writer, std::uint32_t run, std::uint32_t seq) {
    if (!foreign_csv_) {
      foreign_csv_ = std::make_unique<File>(out_ / "foreign.csv");
      std::fputs(csv_comments(provenance(run_source())).c_str(), foreign_csv_->get());
      std::fprintf(foreign_csv_->get(), "topic,writer,run_id,seq\n");
    }
    std::fprintf(foreign_csv_->get(), "%s,%llu,%s,%u\n", topic, static_cast<unsigned long long>(writer),
                 run_hex(run).c_str(), seq);
  }

  [[nodiscard]] bool ambiguous() const {
    return est_writers_.conflict() || health_writers_.conflict() || ack_writers_.conflict();
  }

  void on_truth(const calib_msg_Truth& m) {
    last_sample_ = wall_now();
    truth_[m.run_id] = m;
    std::FILE* f = truth_csv_->get();
    std::fprintf(f, "%s,%s,%s", run_hex(m.run_id).c_str(), bounded(m.scenario).c_str(),
                 bounded(m.scenario_sha256).c_str());
    put_u(f, m.seed);
    put_u(f, m.variant);
    put_u(f, m.n_trackers);
    for (double v : m.theta_true) put_d(f, v);
    for (double v : m.theta_true) put_d(f, v * kArcsecPerRad);
    put_d(f, m.focal_length_true);
    put_d(f, m.focal_length_model);
    put_u(f, m.ticks);
    for (double v : m.C_EK_true) put_d(f, v);
    put_u(f, m.exposure_truths);
    std::fprintf(f, "\n");
  }

  void on_exposure_truth(const calib_msg_ExposureTruth& m) {
    last_sample_ = wall_now();
    exposure_truth_[m.run_id].emplace(m.t, sim::ExposureTheta{m.t, m.image_id, dds::vec3_from(m.theta_true)});
    std::FILE* f = exposure_truth_csv_->get();
    std::fprintf(f, "%s", run_hex(m.run_id).c_str());
    put_u(f, m.seq);
    put_u(f, m.image_id);
    put_d(f, m.t);
    for (double v : m.theta_true) put_d(f, v);
    std::fprintf(f, "\n");
  }

  // The run's theta at each exposure received, in time order; empty: theta constant.
  std::vector<sim::ExposureTheta> exposure_truths() const {
    std::vector<sim::ExposureTheta> out;
    const auto it = exposure_truth_.find(run_);
    if (it != exposure_truth_.end()) {
      for (const auto& [t, e] : it->second) out.push_back(e);
    }
    return out;
  }

  // The true theta and C_EK of a run at an estimate's time t_s: the run's
  // truth, or with a moving truth the one at the exposure t_s (an estimate's
  // t_s is its last marker's exposure; nothing if that truth is not here).
  std::optional<std::pair<Vec3, Mat3>> truth_at(std::uint32_t run, double t_s) const {
    const auto tr = truth_.find(run);
    if (tr == truth_.end()) return std::nullopt;
    const calib_msg_Truth& truth = tr->second;
    if (truth.exposure_truths == 0) {
      return std::make_pair(dds::vec3_from(truth.theta_true), dds::mat3_from(truth.C_EK_true));
    }
    const auto run_truths = exposure_truth_.find(run);
    if (run_truths == exposure_truth_.end()) return std::nullopt;
    const auto e = run_truths->second.find(t_s);
    if (e == run_truths->second.end()) return std::nullopt;
    const Vec3& theta = e->second.theta;
    return std::make_pair(theta, Mat3(rot_exp(theta) * dds::mat3_from(truth.C_EK_model)));
  }

  // The run's truth and every exposure truth it announces are here.
  bool truth_complete() const {
    const auto t = truth_.find(run_);
    return t != truth_.end() && exposure_truths().size() >= t->second.exposure_truths;
  }

  void on_estimate(const calib_msg_CalibrationEstimate& m) {
    adopt_run(m.run_id);
    const CalibrationEstimate e = dds::from_msg(m);
    const Vec3 th = e.theta_hat * kArcsecPerRad;
    const Vec3 sg = sigma_arcsec(e.P);
    std::FILE* f = est_csv_->get();
    std::fprintf(f, "%s", run_hex(m.run_id).c_str());
    put_u(f, m.seq);
    put_u(f, m.tick_seq);
    put_d(f, m.t);
    put_d(f, m.tick_t);
    for (double v : m.theta_hat) put_d(f, v);
    for (int i = 0; i < 3; ++i) put_d(f, th(i));
    for (int i = 0; i < 3; ++i) put_d(f, sg(i));
    for (double v : m.P) put_d(f, v);
    for (double v : m.C_EK) put_d(f, v);
    put_u(f, m.accepted);
    put_u(f, m.rejected);
    put_u(f, m.markers_processed);
    std::fprintf(f, "\n");
    if (m.run_id == run_) estimates_.push_back(EstimateRow{m.run_id, m.tick_seq, e});
    if (!opt_.quiet) {
      std::printf("estimate %4u  t %10.2f s  markers %4u  theta_hat [%+9.2f %+9.2f %+9.2f]\"  sigma [%7.2f %7.2f %7.2f]\"",
                  m.seq, m.t, m.markers_processed, th(0), th(1), th(2), sg(0), sg(1), sg(2));
      if (const auto t = truth_at(m.run_id, e.t_s)) {
        const Vec3 err = calibration_residual_arcsec(t->second, e.C_EK);
        std::printf("  error [%+7.2f %+7.2f %+7.2f]\"", err(0), err(1), err(2));
      }
      std::printf("\n");
      std::fflush(stdout);
    }
  }

  // --next-run: a run first seen ended is dropped (its samples stay in the CSV logs).
  void skip_if_ended_before_join(const calib_msg_TaskHealth& m) {
    if (!opt_.next_run || m.run_id == 0) return;
    if (!m.end_of_run) {
      live_runs_.insert(m.run_id);
      return;
    }
    if (live_runs_.count(m.run_id) > 0 || !ended_before_join_.insert(m.run_id).second) return;
    std::cout << "monitor: run " << run_hex(m.run_id) << " had ended before the monitor joined; waiting for the next run"
              << std::endl;  // at once: a rig script may wait for it
    if (run_ == m.run_id) {
      run_ = 0;
      estimates_.clear();
      have_health_ = false;
      runs_seen_.pop_back();
    }
  }

  void on_health(const calib_msg_TaskHealth& m) {
    skip_if_ended_before_join(m);
    adopt_run(m.run_id);
    ++health_samples_;
    if (!warned_counts_ && (m.task_reason_count != static_cast<std::uint32_t>(kTaskRejectReasonCount) ||
                            m.core_status_count != static_cast<std::uint32_t>(kStatusCount) ||
                            m.link_reason_count != static_cast<std::uint32_t>(dds::kLinkRejectReasonCount))) {
      warned_counts_ = true;
      std::fprintf(stderr,
                   "calib-ground monitor: warning: calib-task counts %u task reasons, %u core statuses, %u link "
                   "reasons; this monitor knows %d, %d, %d (built from another version?): reason names may be off\n",
                   m.task_reason_count, m.core_status_count, m.link_reason_count, kTaskRejectReasonCount,
                   kStatusCount, dds::kLinkRejectReasonCount);
    }
    std::FILE* f = health_csv_->get();
    std::fprintf(f, "%.17g,%s", health_time(), run_hex(m.run_id).c_str());
    put_u(f, m.seq);
    std::fprintf(f, ",%u,%u,%d", m.task_state, m.link_state, m.end_of_run ? 1 : 0);
    put_u(f, m.last_tick_seq);
    put_d(f, m.last_tick_t);
    put_d(f, m.seconds_since_tick);
    put_u(f, m.estimate_sequence);
    put_u(f, m.ticks);
    put_u(f, m.ticks_rejected);
    put_u(f, m.ticks_incomplete);
    for_each_input([&]<class S>(std::type_identity<S>) {
      const calib_msg_InputHealth& in = m.*dds::InputWire<S>::health;
      put_u(f, in.received);
      put_u(f, in.accepted);
      put_u(f, in.rejected_total);
      for (int r = 1; r < kTaskRejectReasonCount; ++r) put_u(f, in.rejected[r]);
    });
    put_u(f, m.centroids_applied);
    put_u(f, m.centroids_pending);
    put_u(f, m.marker_pairs_checked);
    for (int s = 1; s < kStatusCount; ++s) put_u(f, m.core_rejected[s]);
    put_u(f, m.core_unconverged);
    put_u(f, static_cast<unsigned long long>(m.gps_buffer_fill));
    put_u(f, static_cast<unsigned long long>(m.catalogue_size));
    for (int r = 1; r < dds::kLinkRejectReasonCount; ++r) put_u(f, m.link_rejected[r]);
    put_u(f, m.input_writers_matched);
    put_u(f, m.estimate_readers);
    put_u(f, m.gated_runs);
    put_u(f, m.recoveries);
    put_u(f, m.recovery_readmitted);
    put_u(f, m.recovery_log_overflow);
    put_u(f, m.recovery_abandoned);
    std::fprintf(f, "\n");
    if (m.run_id == run_ && (!have_health_ || m.seq >= health_.seq)) {
      health_ = m;
      have_health_ = true;
    }
  }

  bool run_complete() const {
    if (!have_health_ || !health_.end_of_run || health_.run_id != run_) return false;
    if (health_.estimate_sequence == 0) return true;
    for (auto it = estimates_.rbegin(); it != estimates_.rend(); ++it)
      if (it->e.sequence == health_.estimate_sequence) return true;
    return false;
  }

  // The summary: printed, and summary.json (+ the convergence plot).
  void summarise(const std::string& ended) const {
    nlohmann::json j;
    j["ended"] = ended;
    j["run_id"] = run_hex(run_);
    j["domain"] = opt_.domain;
    j["estimates_received"] = estimates_.size();
    j["health_samples"] = health_samples_;
    std::printf("\n=== calib-ground monitor: run %s ended by %s ===\n", run_hex(run_).c_str(), ended.c_str());
    summarise_writers(j);
    const auto tr = truth_.find(run_);
    const calib_msg_Truth* truth = tr != truth_.end() ? &tr->second : nullptr;
    summarise_run(j, truth);
    if (estimates_.empty()) {
      std::printf("no estimate received\n");
      write_json(j);
      return;
    }
    summarise_final(j);
    std::vector<ConvergencePoint> points;
    if (truth != nullptr) points = summarise_error(j, *truth);
    if (have_health_) summarise_health(j);
    std::printf("logs: %s/{estimates,health,truth,exposure_truth}.csv, summary.json\n", out_.c_str());
    write_plot(j, points);
    if (truth != nullptr && truth->exposure_truths > 0) write_track(j);
    write_json(j);
  }

  // The estimates after a marker (not the prior), as a track to score; each
  // sequence once (a restarted task republishes its last estimate, the same bits).
  std::vector<TrackedTheta> live_track() const {
    std::vector<TrackedTheta> track;
    std::set<std::uint32_t> taken;
    for (const EstimateRow& r : estimates_) {
      if (r.e.accepted > 0 && taken.insert(r.e.sequence).second) {
        track.push_back(TrackedTheta{r.e.t_s, 0, r.e.theta_hat, r.e.P});
      }
    }
    return track;
  }

  // A moving truth: the live track beside theta at each exposure, track.csv,
  // and with the plot track.png (theta_hat(t) with +-3 sigma and the truth, per axis).
  void write_track(nlohmann::json& j) const {
    const std::string csv = (out_ / kTrackCsv).string(), png = (out_ / kTrackPng).string();
    try {
      write_track_csv(csv, {"calib-task"}, {live_track()}, truth_at_exposures(exposure_truths()),
                      csv_comments(provenance(run_source()), {{"run_id", run_hex(run_)}}));
      j["track_csv"] = csv;
      std::printf("track: %s", csv.c_str());
      if (opt_.plot) {
        const double days = std::ceil(estimates_.back().e.t_s / 86400.0 * 100.0) / 100.0 + 0.01;
        write_tracking_plot(csv, png, "calib-task over DDS, run " + run_hex(run_) + ": theta_hat(t) against the truth",
                            {{0, "calib-task"}}, 0.0, days);
        j["track_plot"] = png;
        std::printf(", %s", png.c_str());
      }
      std::printf("\n");
    } catch (const std::exception& ex) {
      std::printf("\ntrack not written: %s\n", ex.what());
    }
  }

  // The writers of the task's topics: printed only when there was more than one.
  void summarise_writers(nlohmann::json& j) const {
    est_writers_.summarise();
    health_writers_.summarise();
    ack_writers_.summarise();
    if (ambiguous()) {
      std::printf("AMBIGUOUS: more than one writer of the task's outputs was alive; the result below is the first "
                  "writer's (exit 3)\n");
    }
    j["ambiguous"] = ambiguous();
    j["writers"] = {{"calib_estimate", est_writers_.to_json()},
                    {"calib_health", health_writers_.to_json()},
                    {"calib_tick_ack", ack_writers_.to_json()}};
    nlohmann::json runs = nlohmann::json::array();
    std::string list;
    for (const std::uint32_t id : runs_seen_) {
      runs.push_back(run_hex(id));
      list += (list.empty() ? "" : ", ") + run_hex(id);
    }
    j["run_ids"] = runs;
    if (runs_seen_.size() > 1) std::printf("run ids seen: %s; the summary is of the last\n", list.c_str());
  }

  static void summarise_run(nlohmann::json& j, const calib_msg_Truth* truth) {
    if (truth == nullptr) {
      std::printf("no truth received for this run (the sim had gone before the monitor joined?)\n");
      return;
    }
    const calib_msg_Truth& t = *truth;
    const std::string name = bounded(t.scenario);
    std::printf("scenario %s, seed %llu, variant %llu, %u star tracker(s), %u ticks\n", name.c_str(),
                static_cast<unsigned long long>(t.seed), static_cast<unsigned long long>(t.variant), t.n_trackers,
                t.ticks);
    j["scenario"] = name;
    j["seed"] = t.seed;
    j["variant"] = t.variant;
    j["n_trackers"] = t.n_trackers;
  }

  // Gaps in the sequence (the writer keeps the last 32 for slow readers).
  std::uint32_t missing_estimates() const {
    std::uint32_t missing = 0;
    for (std::size_t i = 1; i < estimates_.size(); ++i) {
      const std::uint32_t a = estimates_[i - 1].e.sequence, b = estimates_[i].e.sequence;
      if (b > a + 1) missing += b - a - 1;
    }
    return missing;
  }

  void summarise_final(nlohmann::json& j) const {
    const std::uint32_t missing = missing_estimates();
    const EstimateRow& last = estimates_.back();
    const CalibrationEstimate& e = last.e;
    const Vec3 th = e.theta_hat * kArcsecPerRad;
    const Vec3 sg = sigma_arcsec(e.P);
    std::printf("estimates received: %zu (sequence %u..%u, %u missing); health samples: %zu\n", estimates_.size(),
                estimates_.front().e.sequence, e.sequence, missing, health_samples_);
    std::printf("final estimate #%u at tick %u (t = %.3f s): %u marker updates, %u accepted, %u rejected\n", e.sequence,
                last.tick_seq, e.t_s, e.markers_processed, e.accepted, e.rejected);
    std::printf("%-28s %12s %12s %12s\n", "arcsec", "axis 1", "axis 2", "axis 3");
    std::printf("%-28s %12.4f %12.4f %12.4f\n", "theta_hat", th(0), th(1), th(2));
    std::printf("%-28s %12.4f %12.4f %12.4f\n", "sigma (sqrt diag P)", sg(0), sg(1), sg(2));
    j["estimates_missing"] = missing;
    j["final"] = final_json(last);
  }

  // The final estimate in summary.json (theta_hat and C_EK also as hex floats, bit-exact).
  static nlohmann::json final_json(const EstimateRow& last) {
    const CalibrationEstimate& e = last.e;
    const Vec3 th = e.theta_hat * kArcsecPerRad;
    const Vec3 sg = sigma_arcsec(e.P);
    nlohmann::json fin;
    fin["seq"] = e.sequence;
    fin["tick_seq"] = last.tick_seq;
    fin["t_s"] = e.t_s;
    fin["tick_t_s"] = e.tick_s;
    fin["markers_processed"] = e.markers_processed;
    fin["accepted"] = e.accepted;
    fin["rejected"] = e.rejected;
    fin["theta_hat_rad"] = {e.theta_hat(0), e.theta_hat(1), e.theta_hat(2)};
    fin["theta_hat_hex"] = {hexfloat(e.theta_hat(0)), hexfloat(e.theta_hat(1)), hexfloat(e.theta_hat(2))};
    fin["theta_hat_arcsec"] = {th(0), th(1), th(2)};
    fin["sigma_arcsec"] = {sg(0), sg(1), sg(2)};
    nlohmann::json c = nlohmann::json::array(), ch = nlohmann::json::array(), p = nlohmann::json::array();
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) {
        c.push_back(e.C_EK(i, k));
        ch.push_back(hexfloat(e.C_EK(i, k)));
        p.push_back(e.P(i, k));
      }
    fin["C_EK"] = c;
    fin["C_EK_hex"] = ch;
    fin["P"] = p;
    return fin;
  }

  // The final error against the truth (a moving truth: at the final
  // estimate's exposure, and the tracking error of every estimate); returns
  // the convergence of every estimate that has a truth.
  std::vector<ConvergencePoint> summarise_error(nlohmann::json& j, const calib_msg_Truth& truth) const {
    const Mat3 C_model = dds::mat3_from(truth.C_EK_model);
    const bool moves = truth.exposure_truths > 0;
    const std::vector<sim::ExposureTheta> moving = exposure_truths();
    if (moves) {
      std::printf("theta moves: its truth at %zu of the run's %u exposures received\n", moving.size(),
                  truth.exposure_truths);
      j["exposure_truths"] = {{"announced", truth.exposure_truths}, {"received", moving.size()}};
    }
    std::vector<ConvergencePoint> points;
    for (const EstimateRow& r : estimates_) {
      const auto t = truth_at(run_, r.e.t_s);
      if (!t) continue;
      ConvergencePoint pt;
      pt.t_s = r.e.t_s;
      pt.markers = static_cast<int>(r.e.markers_processed);
      pt.error_arcsec = calibration_residual_arcsec(t->second, r.e.C_EK);
      pt.sigma_arcsec = sigma_arcsec(r.e.P);
      points.push_back(pt);
    }
    const CalibrationEstimate& last = estimates_.back().e;
    const auto t_last = truth_at(run_, last.t_s);
    if (!t_last) {
      std::printf("no truth at the final estimate's exposure (t = %.3f s): its error is not scored\n", last.t_s);
      return points;
    }
    const Vec3 tt = t_last->first * kArcsecPerRad;
    const Vec3 err = calibration_residual_arcsec(t_last->second, last.C_EK);
    const Vec3 sg = sigma_arcsec(last.P);
    std::printf("%-28s %12.4f %12.4f %12.4f\n", moves ? "theta_true at its exposure" : "theta_true", tt(0), tt(1),
                tt(2));
    std::printf("%-28s %12.4f %12.4f %12.4f\n", "error rot_log(C_true C^T)", err(0), err(1), err(2));
    std::printf("%-28s %12.2f %12.2f %12.2f\n", "error / sigma", err(0) / sg(0), err(1) / sg(1), err(2) / sg(2));
    j["theta_true_arcsec"] = {tt(0), tt(1), tt(2)};
    j["error_arcsec"] = {err(0), err(1), err(2)};
    if (moves) summarise_tracking(j, live_track(), C_model, truth_at_exposures(moving));
    return points;
  }

  // A moving truth: the tracking error of every estimate after a marker, as
  // calib-ground solve and campaign score a track.
  static void summarise_tracking(nlohmann::json& j, const std::vector<TrackedTheta>& track, const Mat3& C_model,
                                 const TruthAt& truth_at) {
    TrackingStats s;
    add_tracking_errors(track, C_model, truth_at, s);
    const Vec3 rms = s.rms_arcsec();
    std::printf("%-28s %12.4f %12.4f %12.4f   NEES %.2f over %ld estimates\n", "tracking RMS (arcsec)", rms(0), rms(1),
                rms(2), s.nees(), s.n);
    j["tracking"] = {{"rms_arcsec", {rms(0), rms(1), rms(2)}}, {"nees", s.nees()}, {"estimates", s.n}};
  }

  void write_plot(nlohmann::json& j, const std::vector<ConvergencePoint>& points) const {
    if (!opt_.plot) return;
    if (points.empty()) {
      std::printf("plot not written: no truth for this run\n");
      return;
    }
    try {
      const std::string title = "calib-task over DDS, run " + run_hex(run_) + ": theta_hat error, +-3 sigma from P";
      write_convergence_plot(points, title, (out_ / kConvergenceCsv).string(), (out_ / kConvergencePng).string(),
                             csv_comments(provenance(run_source()), {{"run_id", run_hex(run_)}}));
      std::printf("plot: %s\n", (out_ / kConvergencePng).c_str());
      j["plot"] = (out_ / kConvergencePng).string();
    } catch (const std::exception& ex) {
      std::printf("plot not written: %s\n", ex.what());
    }
  }

  void summarise_health(nlohmann::json& j) const {
    const calib_msg_TaskHealth& h = health_;
    std::printf("task health #%u: link %s, task %s, %u ticks (%u rejected, %u incomplete)\n", h.seq,
                link_state_name(h.link_state), task_state_name(h.task_state), h.ticks, h.ticks_rejected,
                h.ticks_incomplete);
    nlohmann::json jh;
    jh["link_state"] = link_state_name(h.link_state);
    jh["end_of_run"] = h.end_of_run;
    jh["ticks"] = h.ticks;
    jh["ticks_incomplete"] = h.ticks_incomplete;
    for_each_input([&]<class S>(std::type_identity<S>) {
      jh[InputTraits<S>::name] = summarise_input(InputTraits<S>::name, h.*dds::InputWire<S>::health);
    });
    std::printf("  centroids applied %u, pending %u, core unconverged %u", h.centroids_applied, h.centroids_pending,
                h.core_unconverged);
    jh["centroids_applied"] = h.centroids_applied;
    for (int s = 1; s < kStatusCount; ++s) {
      if (h.core_rejected[s] == 0) continue;
      std::printf(", core %s %u", to_string(static_cast<Status>(s)), h.core_rejected[s]);
      jh["core_rejected"][to_string(static_cast<Status>(s))] = h.core_rejected[s];
    }
    std::printf("\n  link rejections:");
    bool any = false;
    for (int r = 1; r < dds::kLinkRejectReasonCount; ++r) {
      if (h.link_rejected[r] == 0) continue;
      any = true;
      const char* reason = dds::to_string(static_cast<dds::LinkRejectReason>(r));
      std::printf(" %s %u", reason, h.link_rejected[r]);
      jh["link_rejected"][reason] = h.link_rejected[r];
    }
    std::printf(any ? "\n" : " none\n");
    j["health"] = jh;
  }

  // One input's line of the health summary, and its JSON.
  static nlohmann::json summarise_input(const char* name, const calib_msg_InputHealth& in) {
    std::printf("  %-13s received %6u  accepted %6u  rejected %6u", name, in.received, in.accepted, in.rejected_total);
    nlohmann::json ji{{"received", in.received}, {"accepted", in.accepted}, {"rejected", in.rejected_total}};
    for (int r = 1; r < kTaskRejectReasonCount; ++r) {
      if (in.rejected[r] == 0) continue;
      const char* reason = to_string(static_cast<TaskRejectReason>(r));
      std::printf("  %s %u", reason, in.rejected[r]);
      ji["rejected_by_reason"][reason] = in.rejected[r];
    }
    std::printf("\n");
    return ji;
  }

  void write_json(nlohmann::json j) const {
    j["provenance"] = to_json(provenance(run_source()));
    std::ofstream f(out_ / kSummaryJson);
    f << j.dump(2) << "\n";
  }

  MonitorOptions opt_;
  std::filesystem::path out_;
  std::unique_ptr<File> est_csv_, health_csv_, truth_csv_, exposure_truth_csv_, foreign_csv_;
  Held<calib_msg_CalibrationEstimate> held_est_;
  Held<calib_msg_TaskHealth> held_health_;
  Held<calib_msg_TickAck> held_ack_;
  dds::SignalWatcher signals_;
  dds::NodeCore node_;  // before the ports: its participant is deleted last
  dds::ReaderPort<calib_msg_CalibrationEstimate, 64> r_est_;
  dds::ReaderPort<calib_msg_TaskHealth, 64> r_health_;
  dds::ReaderPort<calib_msg_Truth, 4> r_truth_;
  dds::ReaderPort<calib_msg_ExposureTruth, 16> r_exposure_truth_;
  dds::ReaderPort<calib_msg_TickAck, 64> r_ack_;
  WriterWatch est_writers_{"calib_estimate"};
  WriterWatch health_writers_{"calib_health"};
  WriterWatch ack_writers_{"calib_tick_ack"};
  std::vector<std::uint32_t> runs_seen_;  // run ids of the task's samples, in order
  std::set<std::uint32_t> live_runs_;          // --next-run: runs seen before their end
  std::set<std::uint32_t> ended_before_join_;  // --next-run: runs not followed
  std::uint32_t run_{0};
  std::vector<EstimateRow> estimates_;
  std::map<std::uint32_t, calib_msg_Truth> truth_;
  std::map<std::uint32_t, std::map<double, sim::ExposureTheta>> exposure_truth_;  // by run, by exposure time
  calib_msg_TaskHealth health_{};
  bool have_health_{false};
  bool warned_counts_{false};
  std::size_t health_samples_{0};
  double started_{0.0};          // wall_now() at the start of run()
  double last_sample_{0.0};
  double last_health_time_{-1.0};
};

}  // namespace

int run_monitor(const MonitorOptions& opt) {
  const char* uri = dds::ensure_cyclone_config();
  if (const char* bad = dds::cyclone_config_error()) {
    std::fprintf(stderr, "calib-ground monitor: %s\n", bad);
    return 1;
  }
  dds::SignalWatcher::block();
  std::printf("calib-ground monitor: domain %d, CYCLONEDDS_URI=%s%s%s, out dir %s\n", opt.domain, uri,
              dds::cyclone_config_from_user() ? " (user)" : " (repository config)",
              opt.security_dir.empty() ? "" : (", security " + opt.security_dir).c_str(), opt.out_dir.c_str());
  std::fflush(stdout);
  try {
    auto m = std::make_unique<Monitor>(opt);
    return m->run();
  } catch (const std::exception& e) {
    std::cerr << "calib-ground monitor: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace calib::ground
