#include "calib/ground/dds/recorder.hpp"

#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>

#include "calib/common/build_info.hpp"
#include "calib/dds/environment.hpp"
#include "calib/dds/node.hpp"
#include "calib/dds/signals.hpp"
#include "calib/ground/dds/recorder_run.hpp"

namespace calib::ground {

namespace {

using dds::wall_now;

class Recorder {
 public:
  explicit Recorder(const RecorderOptions& o) : opt_(o) {}

  int run() {
    std::error_code ec;
    std::filesystem::create_directories(opt_.out_dir, ec);
    if (ec) {
      std::fprintf(stderr, "calib-ground record: cannot make %s: %s\n", opt_.out_dir.c_str(), ec.message().c_str());
      return 1;
    }
    if (!create()) return 1;
    signals_.start(node_.guard().get());
    const std::string ended = wait_for_the_end();
    signals_.stop();
    if (ended != "end_of_run") {
      std::printf("samples per topic:\n%s", rec_.report(false).c_str());
      std::fflush(stdout);
      std::fprintf(stderr, "calib-ground record: no complete run (%s); still missing: %s; nothing written\n",
                   ended.c_str(), rec_.missing().c_str());
      return 2;
    }
    return write();
  }

 private:
  bool create() {
    dds_return_t rc = node_.create(opt_.domain);
    if (!node_.participant().ok()) {
      std::fprintf(stderr, "calib-ground record: cannot create a participant on domain %d: %s\n", opt_.domain,
                   dds_strretcode(rc));
      return false;
    }
    if (rc == DDS_RETCODE_OK) {
      rc = dds::create_ports(node_.participant(), r_cfg_, r_cat_, r_truth_, r_exposure_truth_, r_st_, r_gps_, r_cen_,
                                   r_tick_);
    }
    if (rc == DDS_RETCODE_OK) {
      rc = node_.attach({&r_cfg_.data, &r_cat_.data, &r_truth_.data, &r_exposure_truth_.data, &r_st_.data, &r_gps_.data, &r_cen_.data,
                         &r_tick_.data});
    }
    if (rc != DDS_RETCODE_OK) {
      std::fprintf(stderr, "calib-ground record: DDS entity creation failed: %s\n", dds_strretcode(rc));
      return false;
    }
    return true;
  }

  // "end_of_run", "timeout" or "signal".
  std::string wait_for_the_end() {
    double last_sample = wall_now();
    double ended_at = 0.0;
    for (;;) {
      (void)node_.waitset().wait(DDS_MSECS(100));
      if (signals_.requested()) return "signal";
      const double now = wall_now();
      if (take_all()) last_sample = now;
      if (rec_.ended()) {
        if (ended_at == 0.0) ended_at = now;
        // The truth is usually here long before; a set without one is still a data set.
        if (rec_.has_truth() || now - ended_at >= opt_.truth_wait_s) return "end_of_run";
      }
      if (now - last_sample > opt_.timeout_s) return "timeout";
    }
  }

  // True if any sample was taken.
  bool take_all() {
    std::size_t n = 0;
    const auto take = [&](const auto& m, const dds_sample_info_t& info) {
      rec_.take(m, info.publication_handle);
      ++n;
    };
    // The readers in any order: DDS orders one writer's samples, not the topics.
    (void)r_cfg_.drain(take);
    (void)r_cat_.drain(take);
    (void)r_truth_.drain(take);
    (void)r_exposure_truth_.drain(take);
    (void)r_st_.drain(take);
    (void)r_gps_.drain(take);
    (void)r_cen_.drain(take);
    (void)r_tick_.drain(take);
    return n > 0;
  }

  int write() {
    const std::string origin = std::string("calib-ground ") + version() + " (" + git_describe() + "), DDS domain " +
                               std::to_string(opt_.domain);
    const RunRecording::Result r = rec_.finish(origin);
    std::string refused;
    for (const auto& why : r.refusals) refused += "  " + why + "\n";
    if (refused.empty()) {
      const std::string why = write_and_verify(r.set, opt_.out_dir);
      if (!why.empty()) refused = "  " + why + "\n";
    }
    char run[16];
    std::snprintf(run, sizeof run, "0x%08x", rec_.run_id());
    if (!refused.empty()) {
      std::printf("samples per topic:\n%s", rec_.report(false).c_str());
      std::fflush(stdout);
      std::fprintf(stderr, "calib-ground record: run %s refused, not written as a data set:\n%s", run, refused.c_str());
      return 3;
    }
    std::printf("calib-ground record: run %s recorded in %s: %s; %zu ticks, the ones calib-sim --replay plays\n", run,
                opt_.out_dir.c_str(), sim::summary(r.set).c_str(), rec_.tick_count());
    std::printf("samples per topic:\n%s", rec_.report(true).c_str());
    return 0;
  }

  RecorderOptions opt_;
  RunRecording rec_;
  dds::SignalWatcher signals_;
  dds::NodeCore node_;  // before the ports: its participant is deleted last
  dds::ReaderPort<calib_msg_CalibrationConfig, 4> r_cfg_;
  dds::ReaderPort<calib_msg_MarkerCatalogue, 2> r_cat_;
  dds::ReaderPort<calib_msg_Truth, 4> r_truth_;
  dds::ReaderPort<calib_msg_ExposureTruth, 16> r_exposure_truth_;
  dds::ReaderPort<calib_msg_StarTrackerAttitude, 64> r_st_;
  dds::ReaderPort<calib_msg_GpsFix, 32> r_gps_;
  dds::ReaderPort<calib_msg_CentroidBatch, 8> r_cen_;
  dds::ReaderPort<calib_msg_SimTick, 32> r_tick_;
};

}  // namespace

int run_recorder(const RecorderOptions& opt) {
  const char* uri = dds::ensure_cyclone_config();
  if (const char* bad = dds::cyclone_config_error()) {
    std::fprintf(stderr, "calib-ground record: %s\n", bad);
    return 1;
  }
  dds::SignalWatcher::block();
  std::printf("calib-ground record: domain %d, CYCLONEDDS_URI=%s%s, out dir %s\n", opt.domain, uri,
              dds::cyclone_config_from_user() ? " (user)" : " (repository config)", opt.out_dir.c_str());
  std::fflush(stdout);
  try {
    auto r = std::make_unique<Recorder>(opt);
    return r->run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calib-ground record: %s\n", e.what());
    return 1;
  }
}

}  // namespace calib::ground
