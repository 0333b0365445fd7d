#pragma once
// The breakdown of the lock-step DDS path from the two processes' trace
// stamps (calib/dds/trace.hpp): per tick, the telescoping parts of the tick
// round trip (sim's first sample write -> ack taken) and, for ticks with an
// estimate, of centroid -> estimate (first sample write -> estimate taken).
// Used by bench_dds_breakdown and checked on synthetic stamps by
// tests/dds/test_trace.cpp.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "calib/dds/trace.hpp"

namespace calib::bench {

// The parts, in path order. Each is the time between two stamps; the parts of
// a path add up to its total exactly: the round trip is every part from
// kSampleWrites to kSimTake except the task's writes made after the ack's
// (on_round_trip), centroid -> estimate the parts up to the task's writes up
// to the estimate's, then kEstimateDelivery and kEstimateTake. A delivery
// stamp taken by Cyclone's receive thread before the write call returned
// makes the write's delivery part negative (the write part holds it then).
enum Part : int {
  kSampleWrites,      // sim: the tick's sample writes (serialisation + send)
  kTickWrite,         // sim: the SimTick's write
  kTickDelivery,      // Cyclone: tick write returned -> the task's reader has it
  kTaskWakeUp,        // task: tick in its reader -> its waitset wait returned
  kTaskDrain,         // task: wake-up -> every reader drained, the tick queued
  kTaskCompute,       // task: feed + CalibrationTask::step
  kEstimateWrite,     // task: the estimate's write (ticks with an estimate)
  kHealthWrite,       // task: the health's write
  kAckWrite,          // task: the ack's write
  kAckDelivery,       // Cyclone: ack write returned -> the sim's reader has it
  kSimWakeUp,         // sim: ack in its reader -> wait_ack's waitset wait returned
  kSimTake,           // sim: wake-up -> the ack taken
  kEstimateDelivery,  // Cyclone: estimate write returned -> the benchmark's reader has it
  kEstimateTake,      // benchmark: estimate in its reader -> taken
  kPartCount
};

inline const char* part_name(int p) {
  static const char* const names[kPartCount] = {
      "sim: sample writes",        "sim: tick write",           "Cyclone: tick delivery",
      "task: waitset wake-up",     "task: drain",               "task: compute",
      "task: estimate write",      "task: health write",        "task: ack write",
      "Cyclone: ack delivery",     "sim: waitset wake-up",      "sim: take the ack",
      "Cyclone: estimate delivery", "bench: wake-up + take the estimate"};
  return p >= 0 && p < kPartCount ? names[p] : "?";
}

struct TickParts {
  std::uint32_t run{0};
  std::uint32_t seq{0};
  bool has_estimate{false};
  double us[kPartCount]{};     // NaN-free: parts a tick does not have stay 0
  bool present[kPartCount]{};
  bool on_round_trip[kPartCount]{};  // the part lies between the first sample write and the ack taken
  bool on_to_estimate[kPartCount]{};  // ... between the first sample write and the estimate taken
  double round_trip_us{0.0};   // first sample write -> ack taken
  double to_estimate_us{0.0};  // first sample write -> estimate taken (has_estimate)
};

namespace detail {
using dds::TracePoint;
using dds::TraceStamp;

// The earliest stamp of point p at or after t (delivery stamps carry no seq).
inline std::optional<std::int64_t> first_at_or_after(const std::vector<std::int64_t>& sorted, std::int64_t t) {
  const auto it = std::lower_bound(sorted.begin(), sorted.end(), t);
  if (it == sorted.end()) return std::nullopt;
  return *it;
}
// The latest stamp at or before t.
inline std::optional<std::int64_t> last_at_or_before(const std::vector<std::int64_t>& sorted, std::int64_t t) {
  const auto it = std::upper_bound(sorted.begin(), sorted.end(), t);
  if (it == sorted.begin()) return std::nullopt;
  return *(it - 1);
}
}  // namespace detail

// Joins the stamps of both processes (any order) into one TickParts per tick
// that has its whole round trip stamped. Ticks missing a stamp are left out
// and counted in *incomplete.
inline std::vector<TickParts> breakdown(const std::vector<dds::TraceStamp>& stamps, std::size_t* incomplete = nullptr) {
  using detail::TracePoint;
  using Key = std::pair<std::uint32_t, std::uint32_t>;  // run, seq
  std::map<Key, std::map<TracePoint, std::int64_t>> by_tick;
  std::map<Key, std::vector<std::int64_t>> sim_wakes;
  std::map<std::uint32_t, std::vector<std::int64_t>> task_wakes;  // by run
  std::vector<std::int64_t> tick_delivered, ack_delivered, est_delivered;
  for (const dds::TraceStamp& s : stamps) {
    switch (s.point) {
      case TracePoint::kTaskTickDelivered: tick_delivered.push_back(s.ns); break;
      case TracePoint::kSimAckDelivered: ack_delivered.push_back(s.ns); break;
      case TracePoint::kEstimateDelivered: est_delivered.push_back(s.ns); break;
      case TracePoint::kTaskWake: task_wakes[s.run].push_back(s.ns); break;
      case TracePoint::kSimWake: sim_wakes[{s.run, s.seq}].push_back(s.ns); break;
      default: {
        auto& m = by_tick[{s.run, s.seq}];
        if (m.find(s.point) == m.end()) m[s.point] = s.ns;  // the first of a repeated point
      }
    }
  }
  for (auto* v : {&tick_delivered, &ack_delivered, &est_delivered}) std::sort(v->begin(), v->end());
  for (auto& [k, v] : task_wakes) std::sort(v.begin(), v.end());
  for (auto& [k, v] : sim_wakes) std::sort(v.begin(), v.end());

  std::vector<TickParts> out;
  std::size_t missing = 0;
  for (const auto& tick : by_tick) {
    const auto& key = tick.first;
    const auto& m = tick.second;  // not a structured binding: the lambda below captures it (clang 14)
    const auto get = [&](TracePoint p) -> std::optional<std::int64_t> {
      const auto it = m.find(p);
      if (it == m.end()) return std::nullopt;
      return it->second;
    };
    const auto A = get(TracePoint::kSimSamplesBegin), B = get(TracePoint::kSimSamplesEnd),
               C = get(TracePoint::kSimTickWritten), Dr = get(TracePoint::kTaskDrained),
               St = get(TracePoint::kTaskStepped), Hw = get(TracePoint::kTaskHealthWritten),
               Aw = get(TracePoint::kTaskAckWritten), F = get(TracePoint::kSimAckTaken);
    if (!A || !B || !C || !Dr || !St || !Hw || !Aw || !F) {
      if (A || F) ++missing;  // a tick the sim played (other keys: set-up acks and the like)
      continue;
    }
    // The task's writes in the order it made them: each part runs from the
    // previous stamp; the delivery of a write is the first at or after its start.
    const auto Ew = get(TracePoint::kTaskEstimateWritten);
    std::vector<std::pair<std::int64_t, Part>> writes = {{*Hw, kHealthWrite}, {*Aw, kAckWrite}};
    if (Ew) writes.emplace_back(*Ew, kEstimateWrite);
    std::sort(writes.begin(), writes.end());
    std::int64_t write_start[kPartCount]{};
    std::int64_t prev = *St;
    for (const auto& [ts, part] : writes) {
      write_start[part] = prev;
      prev = ts;
    }
    auto TD = detail::first_at_or_after(tick_delivered, *B);
    const auto W = detail::last_at_or_before(task_wakes[key.first], *Dr);
    auto AD = detail::first_at_or_after(ack_delivered, write_start[kAckWrite]);
    if (!TD || !W || !AD) {
      ++missing;
      continue;
    }
    // Cyclone calls the listener after the sample is in the reader, so the
    // reader's own thread can take it first: a delivery stamp later than the
    // wake that took the sample counts as at that wake.
    if (*TD > *W) TD = *W;
    const auto sw = sim_wakes.find(key);
    std::optional<std::int64_t> E;
    if (sw != sim_wakes.end()) E = detail::last_at_or_before(sw->second, *F);
    if (*AD > *F) AD = *F;
    if (!E || *E < *AD) E = *AD;  // the ack was there when wait_ack looked: no wake-up
    TickParts t;
    t.run = key.first;
    t.seq = key.second;
    const auto set = [&](Part p, std::int64_t from, std::int64_t to) {
      t.us[p] = 1e-3 * static_cast<double>(to - from);
      t.present[p] = true;
    };
    set(kSampleWrites, *A, *B);
    set(kTickWrite, *B, *C);
    set(kTickDelivery, *C, *TD);
    set(kTaskWakeUp, *TD, *W);
    set(kTaskDrain, *W, *Dr);
    set(kTaskCompute, *Dr, *St);
    for (const auto& [ts, part] : writes) set(part, write_start[part], ts);
    set(kAckDelivery, *Aw, *AD);
    set(kSimWakeUp, *AD, *E);
    set(kSimTake, *E, *F);
    t.round_trip_us = 1e-3 * static_cast<double>(*F - *A);
    for (int p = kSampleWrites; p <= kSimTake; ++p) t.on_round_trip[p] = true;
    for (const auto& [ts, part] : writes) t.on_round_trip[part] = ts <= *Aw;
    const auto ET = get(TracePoint::kEstimateTaken);
    if (Ew && ET) {
      auto ED = detail::first_at_or_after(est_delivered, write_start[kEstimateWrite]);
      if (ED && *ED > *ET) ED = *ET;
      if (ED) {
        t.has_estimate = true;
        set(kEstimateDelivery, *Ew, *ED);
        set(kEstimateTake, *ED, *ET);
        t.to_estimate_us = 1e-3 * static_cast<double>(*ET - *A);
        for (int p = kSampleWrites; p <= kTaskCompute; ++p) t.on_to_estimate[p] = true;
        for (const auto& [ts, part] : writes) t.on_to_estimate[part] = ts <= *Ew;
        t.on_to_estimate[kEstimateDelivery] = t.on_to_estimate[kEstimateTake] = true;
      }
    }
    out.push_back(t);
  }
  if (incomplete != nullptr) *incomplete = missing;
  return out;
}

// The value at quantile q of v (sorted in place); 0 for an empty v.
inline double quantile(std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

// A trace file of calib-task (LatencyTrace::write_csv) appended to `out`; false if unreadable or malformed.
inline bool read_trace_csv(const std::string& path, std::vector<dds::TraceStamp>& out) {
  std::ifstream f(path);
  if (!f) return false;
  std::string line;
  if (!std::getline(f, line) || line != "point,run,seq,ns") return false;
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::string name, run, seq, ns;
    if (!std::getline(ss, name, ',') || !std::getline(ss, run, ',') || !std::getline(ss, seq, ',') ||
        !std::getline(ss, ns)) {
      return false;
    }
    dds::TraceStamp s;
    int p = 0;
    while (p < static_cast<int>(dds::TracePoint::kCount) &&
           name != dds::to_string(static_cast<dds::TracePoint>(p))) {
      ++p;
    }
    if (p == static_cast<int>(dds::TracePoint::kCount)) return false;
    s.point = static_cast<dds::TracePoint>(p);
    s.run = static_cast<std::uint32_t>(std::stoul(run));
    s.seq = static_cast<std::uint32_t>(std::stoul(seq));
    s.ns = std::stoll(ns);
    out.push_back(s);
  }
  return true;
}

}  // namespace calib::bench
