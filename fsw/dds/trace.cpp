#include "calib/dds/trace.hpp"

#include <cstdio>
#include <ctime>

namespace calib::dds {

const char* to_string(TracePoint p) {
  switch (p) {
    case TracePoint::kSimSamplesBegin: return "sim_samples_begin";
    case TracePoint::kSimSamplesEnd: return "sim_samples_end";
    case TracePoint::kSimTickWritten: return "sim_tick_written";
    case TracePoint::kSimAckDelivered: return "sim_ack_delivered";
    case TracePoint::kSimWake: return "sim_wake";
    case TracePoint::kSimAckTaken: return "sim_ack_taken";
    case TracePoint::kEstimateDelivered: return "estimate_delivered";
    case TracePoint::kEstimateTaken: return "estimate_taken";
    case TracePoint::kTaskTickDelivered: return "task_tick_delivered";
    case TracePoint::kTaskWake: return "task_wake";
    case TracePoint::kTaskDrained: return "task_drained";
    case TracePoint::kTaskStepped: return "task_stepped";
    case TracePoint::kTaskEstimateWritten: return "task_estimate_written";
    case TracePoint::kTaskHealthWritten: return "task_health_written";
    case TracePoint::kTaskAckWritten: return "task_ack_written";
    case TracePoint::kCount: break;
  }
  return "?";
}

std::int64_t LatencyTrace::now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

void LatencyTrace::stamp(TracePoint p, std::uint32_t run, std::uint32_t seq) {
  const std::int64_t t = now_ns();
  const std::uint32_t i = next_.fetch_add(1, std::memory_order_relaxed);
  TraceStamp& s = ring_[i % kCapacity];
  s.ns = t;
  s.run = run;
  s.seq = seq;
  s.point = p;
}

std::uint32_t LatencyTrace::size() const {
  const std::uint32_t n = next_.load(std::memory_order_acquire);
  return n < kCapacity ? n : kCapacity;
}

std::uint32_t LatencyTrace::dropped() const {
  const std::uint32_t n = next_.load(std::memory_order_acquire);
  return n < kCapacity ? 0 : n - kCapacity;
}

const TraceStamp& LatencyTrace::at(std::uint32_t i) const {
  return ring_[(dropped() + i) % kCapacity];
}

void LatencyTrace::clear() { next_.store(0, std::memory_order_release); }

bool LatencyTrace::write_csv(const char* path) const {
  std::FILE* f = std::fopen(path, "w");
  if (f == nullptr) return false;
  std::fprintf(f, "point,run,seq,ns\n");
  const std::uint32_t n = size();
  for (std::uint32_t i = 0; i < n; ++i) {
    const TraceStamp& s = at(i);
    std::fprintf(f, "%s,%u,%u,%lld\n", to_string(s.point), s.run, s.seq, static_cast<long long>(s.ns));
  }
  return std::fclose(f) == 0;
}

namespace {
template <TracePoint P>
void on_data(dds_entity_t /*reader*/, void* arg) {
  static_cast<LatencyTrace*>(arg)->stamp(P, 0, 0);
}
}  // namespace

dds_return_t install_delivery_stamp(dds_entity_t reader, LatencyTrace* trace, TracePoint p) {
  dds_on_data_available_fn fn = nullptr;
  switch (p) {
    case TracePoint::kSimAckDelivered: fn = on_data<TracePoint::kSimAckDelivered>; break;
    case TracePoint::kEstimateDelivered: fn = on_data<TracePoint::kEstimateDelivered>; break;
    case TracePoint::kTaskTickDelivered: fn = on_data<TracePoint::kTaskTickDelivered>; break;
    default: return DDS_RETCODE_BAD_PARAMETER;
  }
  dds_listener_t* l = dds_create_listener(trace);
  if (l == nullptr) return DDS_RETCODE_OUT_OF_RESOURCES;
  dds_lset_data_available(l, fn);
  const dds_return_t rc = dds_set_listener(reader, l);
  dds_delete_listener(l);
  return rc;
}

}  // namespace calib::dds
