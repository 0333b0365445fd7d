// The latency trace (calib/dds/trace.hpp) and the breakdown built from it
// (tests/bench/breakdown.hpp): the ring's order and overwrite, the CSV round
// trip, and the parts of synthetic ticks whose every stamp is known.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <string>
#include <unistd.h>
#include <vector>

#include "breakdown.hpp"
#include "calib/dds/trace.hpp"

namespace calib {
namespace {

using dds::LatencyTrace;
using dds::TracePoint;
using dds::TraceStamp;

TEST(LatencyTrace, KeepsOrderAndOverwritesTheOldestWhenFull) {
  auto t = std::make_unique<LatencyTrace>();
  EXPECT_EQ(t->size(), 0u);
  const std::uint32_t n = LatencyTrace::kCapacity + 5;
  for (std::uint32_t i = 0; i < n; ++i) t->stamp(TracePoint::kTaskWake, 7, i);
  EXPECT_EQ(t->size(), LatencyTrace::kCapacity);
  EXPECT_EQ(t->dropped(), 5u);
  EXPECT_EQ(t->at(0).seq, 5u);  // the oldest kept
  EXPECT_EQ(t->at(LatencyTrace::kCapacity - 1).seq, n - 1);
  for (std::uint32_t i = 1; i < t->size(); ++i) ASSERT_LE(t->at(i - 1).ns, t->at(i).ns) << i;
  t->clear();
  EXPECT_EQ(t->size(), 0u);
}

TEST(LatencyTrace, CsvRoundTripsEveryPoint) {
  auto t = std::make_unique<LatencyTrace>();
  for (int p = 0; p < static_cast<int>(TracePoint::kCount); ++p) {
    t->stamp(static_cast<TracePoint>(p), 0xabcdef01u, static_cast<std::uint32_t>(p * 3));
  }
  const std::string path = ::testing::TempDir() + "trace-" + std::to_string(getpid()) + ".csv";
  ASSERT_TRUE(t->write_csv(path.c_str()));
  std::vector<TraceStamp> back;
  ASSERT_TRUE(bench::read_trace_csv(path, back));
  std::remove(path.c_str());
  ASSERT_EQ(back.size(), t->size());
  for (std::uint32_t i = 0; i < t->size(); ++i) {
    EXPECT_EQ(back[i].point, t->at(i).point) << i;
    EXPECT_EQ(back[i].run, t->at(i).run) << i;
    EXPECT_EQ(back[i].seq, t->at(i).seq) << i;
    EXPECT_EQ(back[i].ns, t->at(i).ns) << i;
  }
  EXPECT_STREQ(dds::to_string(TracePoint::kTaskAckWritten), "task_ack_written");
}

// One tick's stamps at known times (ns), both processes' and the listeners'.
void add_tick(std::vector<TraceStamp>& s, std::uint32_t run, std::uint32_t seq, std::int64_t t0, bool estimate,
              bool ack_first) {
  const auto at = [&](TracePoint p, std::int64_t dt, std::uint32_t sq) { s.push_back({t0 + dt, run, sq, p}); };
  at(TracePoint::kSimSamplesBegin, 0, seq);
  at(TracePoint::kSimSamplesEnd, 10'000, seq);  // 10 us of sample writes
  at(TracePoint::kTaskWake, 11'000, 0);         // an earlier wake (for the samples): not the tick's
  at(TracePoint::kSimTickWritten, 13'000, seq);
  at(TracePoint::kTaskTickDelivered, 16'000, 0);
  at(TracePoint::kTaskWake, 20'000, 0);
  at(TracePoint::kTaskDrained, 22'000, seq);
  at(TracePoint::kTaskStepped, 30'000, seq);
  std::int64_t w = 30'000;
  if (estimate) at(TracePoint::kTaskEstimateWritten, w += 5'000, seq);  // 35
  const std::int64_t est_written = w;
  if (ack_first) {
    at(TracePoint::kTaskAckWritten, w += 3'000, seq);
    at(TracePoint::kTaskHealthWritten, w += 4'000, seq);
  } else {
    at(TracePoint::kTaskHealthWritten, w += 4'000, seq);
    at(TracePoint::kTaskAckWritten, w += 3'000, seq);
  }
  const std::int64_t ack_written = ack_first ? w - 4'000 : w;
  at(TracePoint::kSimAckDelivered, ack_written + 6'000, 0);
  at(TracePoint::kSimWake, ack_written + 1'000, seq);  // a wake before the ack came (health)
  at(TracePoint::kSimWake, ack_written + 9'000, seq);
  at(TracePoint::kSimAckTaken, ack_written + 11'000, seq);
  if (estimate) {
    at(TracePoint::kEstimateDelivered, est_written + 2'000, 0);
    at(TracePoint::kEstimateTaken, est_written + 7'000, seq);
  }
}

TEST(Breakdown, PartsOfSyntheticTicksAddUpToTheirTotals) {
  std::vector<TraceStamp> s;
  add_tick(s, 5, 1, 1'000'000, false, false);
  add_tick(s, 5, 2, 2'000'000, true, false);
  add_tick(s, 5, 3, 3'000'000, true, true);
  s.push_back({4'000'000, 5, 4, TracePoint::kSimSamplesBegin});  // a tick without its ack: left out
  std::size_t incomplete = 0;
  const std::vector<bench::TickParts> ticks = bench::breakdown(s, &incomplete);
  ASSERT_EQ(ticks.size(), 3u);
  EXPECT_EQ(incomplete, 1u);

  const bench::TickParts& a = ticks[0];
  EXPECT_EQ(a.seq, 1u);
  EXPECT_FALSE(a.has_estimate);
  EXPECT_DOUBLE_EQ(a.us[bench::kSampleWrites], 10.0);
  EXPECT_DOUBLE_EQ(a.us[bench::kTickWrite], 3.0);
  EXPECT_DOUBLE_EQ(a.us[bench::kTickDelivery], 3.0);
  EXPECT_DOUBLE_EQ(a.us[bench::kTaskWakeUp], 4.0);  // the wake after the delivery, not the one before
  EXPECT_DOUBLE_EQ(a.us[bench::kTaskDrain], 2.0);
  EXPECT_DOUBLE_EQ(a.us[bench::kTaskCompute], 8.0);
  EXPECT_FALSE(a.present[bench::kEstimateWrite]);
  EXPECT_DOUBLE_EQ(a.us[bench::kHealthWrite], 4.0);
  EXPECT_DOUBLE_EQ(a.us[bench::kAckWrite], 3.0);
  EXPECT_DOUBLE_EQ(a.us[bench::kAckDelivery], 6.0);
  EXPECT_DOUBLE_EQ(a.us[bench::kSimWakeUp], 3.0);  // the last wake before the take
  EXPECT_DOUBLE_EQ(a.us[bench::kSimTake], 2.0);
  EXPECT_DOUBLE_EQ(a.round_trip_us, 48.0);
  double sum = 0.0;
  for (int p = 0; p < bench::kPartCount; ++p)
    if (a.on_round_trip[p]) sum += a.us[p];
  EXPECT_DOUBLE_EQ(sum, a.round_trip_us);

  const bench::TickParts& b = ticks[1];
  ASSERT_TRUE(b.has_estimate);
  EXPECT_DOUBLE_EQ(b.us[bench::kEstimateWrite], 5.0);
  EXPECT_DOUBLE_EQ(b.us[bench::kEstimateDelivery], 2.0);
  EXPECT_DOUBLE_EQ(b.us[bench::kEstimateTake], 5.0);
  EXPECT_DOUBLE_EQ(b.to_estimate_us, 42.0);
  double est_sum = 0.0;
  for (int p = 0; p < bench::kPartCount; ++p)
    if (b.on_to_estimate[p]) est_sum += b.us[p];
  EXPECT_DOUBLE_EQ(est_sum, b.to_estimate_us);
  EXPECT_FALSE(b.on_to_estimate[bench::kHealthWrite]);

  // Ack before health: the health write is no part of the round trip.
  const bench::TickParts& c = ticks[2];
  EXPECT_DOUBLE_EQ(c.us[bench::kAckWrite], 3.0);
  EXPECT_DOUBLE_EQ(c.us[bench::kHealthWrite], 4.0);
  EXPECT_FALSE(c.on_round_trip[bench::kHealthWrite]);
  EXPECT_TRUE(c.on_round_trip[bench::kAckWrite]);
  EXPECT_DOUBLE_EQ(c.round_trip_us, 30.0 + 5.0 + 3.0 + 11.0);
  sum = 0.0;
  for (int p = 0; p < bench::kPartCount; ++p)
    if (c.on_round_trip[p]) sum += c.us[p];
  EXPECT_DOUBLE_EQ(sum, c.round_trip_us);
}

TEST(Breakdown, ADeliveryStampAfterTheWakeThatTookTheSampleCountsAtThatWake) {
  std::vector<TraceStamp> s;
  add_tick(s, 9, 1, 1'000'000, false, false);
  for (TraceStamp& x : s)
    if (x.point == TracePoint::kTaskTickDelivered) x.ns = 1'021'000;  // after the wake at 20 us, before the drain
  const std::vector<bench::TickParts> ticks = bench::breakdown(s);
  ASSERT_EQ(ticks.size(), 1u);
  EXPECT_DOUBLE_EQ(ticks[0].us[bench::kTickDelivery], 7.0);
  EXPECT_DOUBLE_EQ(ticks[0].us[bench::kTaskWakeUp], 0.0);
  EXPECT_DOUBLE_EQ(ticks[0].round_trip_us, 48.0);
}

TEST(Breakdown, Quantile) {
  std::vector<double> v{5, 1, 4, 2, 3};
  EXPECT_DOUBLE_EQ(bench::quantile(v, 0.5), 3.0);
  EXPECT_DOUBLE_EQ(bench::quantile(v, 0.9), 5.0);
  std::vector<double> none;
  EXPECT_DOUBLE_EQ(bench::quantile(none, 0.5), 0.0);
}

}  // namespace
}  // namespace calib
