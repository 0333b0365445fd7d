#pragma once
// Latency trace of the lock-step DDS path (docs/performance.md "DDS path
// breakdown"): CLOCK_MONOTONIC stamps at named points of a tick, taken by
// calib-task (CALIB_DDS_TRACE=FILE) and by the sim's LockStepPlayer
// (set_trace), so that a tool can cut the tick round trip and centroid ->
// estimate into their parts. Both processes run on one machine, so their
// CLOCK_MONOTONIC stamps are comparable.
//
// Off by default, and then free: the nodes hold a null LatencyTrace* and each
// stamp point is one test of that pointer. On, a stamp is one clock_gettime
// and one store into a fixed ring (no heap, no lock, no exceptions); the
// stamps of Cyclone's receive thread (the listeners installed only while
// tracing, see install_delivery_stamp) share the ring through an atomic index.
// When the ring is full the oldest stamps are overwritten (dropped() says how
// many).
#include <atomic>
#include <cstdint>

#include <dds/dds.h>

namespace calib::dds {

enum class TracePoint : std::uint8_t {
  // The sim side (LockStepPlayer), seq = the tick's seq.
  kSimSamplesBegin,    // before the first sample write of the tick
  kSimSamplesEnd,      // after its last sample write (and the flush of a batch)
  kSimTickWritten,     // the SimTick's write returned
  kSimAckDelivered,    // Cyclone's receive thread delivered a TickAck (listener; seq 0)
  kSimWake,            // a waitset wait of wait_ack returned (seq: the awaited tick)
  kSimAckTaken,        // the awaited ack was taken
  kEstimateDelivered,  // a reader of the estimate (the benchmark's) got one from Cyclone (listener; seq 0)
  kEstimateTaken,      // ... and took the tick's estimate (seq: its tick)
  // The task side (TaskNode), seq = the tick's seq unless said otherwise.
  kTaskTickDelivered,  // Cyclone's receive thread delivered a SimTick (listener; seq 0)
  kTaskWake,           // the loop's waitset wait returned (seq 0)
  kTaskDrained,        // every reader drained in the wake that queued the tick
  kTaskStepped,        // CalibrationTask::step of the tick returned
  kTaskEstimateWritten,
  kTaskHealthWritten,  // the health write of process_tick returned
  kTaskAckWritten,
  kCount
};

const char* to_string(TracePoint p);

struct TraceStamp {
  std::int64_t ns{0};    // CLOCK_MONOTONIC
  std::uint32_t run{0};  // the run id (0 where the point does not know it)
  std::uint32_t seq{0};
  TracePoint point{};  // zero: a static ring is all zero, in .bss
};

class LatencyTrace {
 public:
  static constexpr std::uint32_t kCapacity = 1u << 18;  // ~10 stamps a tick per process: 20000 ticks fit (6 MB)

  static std::int64_t now_ns();
  void stamp(TracePoint p, std::uint32_t run, std::uint32_t seq);

  // The stamps in recording order (the last kCapacity when more were taken).
  [[nodiscard]] std::uint32_t size() const;
  [[nodiscard]] const TraceStamp& at(std::uint32_t i) const;
  [[nodiscard]] std::uint32_t dropped() const;
  void clear();
  // "point,run,seq,ns" lines with a header; false if the file cannot be written.
  bool write_csv(const char* path) const;

 private:
  TraceStamp ring_[kCapacity]{};
  std::atomic<std::uint32_t> next_{0};
};

// Stamps p (run 0, seq 0) from Cyclone's receive thread each time `reader`
// gets data: a data-available listener, for tracing only. The listener object
// is deleted here once set (the reader keeps a copy). DDS_RETCODE_OK or the error.
dds_return_t install_delivery_stamp(dds_entity_t reader, LatencyTrace* trace, TracePoint p);

}  // namespace calib::dds
