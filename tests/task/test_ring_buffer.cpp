#include <gtest/gtest.h>

#include "calib/core/sensor_samples.hpp"
#include "calib/task/interpolation.hpp"
#include "calib/task/ring_buffer.hpp"

namespace calib {
namespace {

TEST(RingBuffer, FifoAndFull) {
  RingBuffer<int, 4> b;
  EXPECT_TRUE(b.empty());
  EXPECT_EQ(b.capacity(), 4);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(b.push_back(i));
  EXPECT_TRUE(b.full());
  EXPECT_FALSE(b.push_back(99));  // full: refused, unchanged
  EXPECT_EQ(b.size(), 4);
  EXPECT_EQ(b.back(), 3);
  b.pop_front();
  EXPECT_EQ(b.front(), 1);
  b.pop_front(10);
  EXPECT_TRUE(b.empty());
  b.pop_front(0);
  EXPECT_TRUE(b.empty());
}

// After any sequence of pushes and pops, data() is one contiguous run of the
// live elements, oldest first - including across the wrap-around.
TEST(RingBuffer, ContiguousAcrossWrapAround) {
  RingBuffer<int, 5> b;
  int next = 0;
  int oldest = 0;
  for (int round = 0; round < 40; ++round) {
    const int pushes = 1 + round % 4;
    for (int i = 0; i < pushes && !b.full(); ++i) ASSERT_TRUE(b.push_back(next++));
    const int pops = round % 3;
    const int popped = pops < b.size() ? pops : b.size();
    b.pop_front(pops);
    oldest += popped;
    const int* d = b.data();
    for (int i = 0; i < b.size(); ++i) {
      ASSERT_EQ(d[i], oldest + i) << "round " << round;
      ASSERT_EQ(b[i], oldest + i);
    }
  }
}

TEST(RingBuffer, TrimKeepsLastSampleAtOrBeforeHorizon) {
  RingBuffer<GpsFix, 8> b;
  for (int i = 0; i < 6; ++i) {
    GpsFix g;
    g.t_s = i;
    ASSERT_TRUE(b.push_back(g));
  }
  auto t = [](const GpsFix& g) { return g.t_s; };
  EXPECT_EQ(b.trim_keep_last_at_or_before(-1.0, t), 0);
  EXPECT_EQ(b.trim_keep_last_at_or_before(2.5, t), 2);  // keeps 2, 3, 4, 5
  EXPECT_EQ(b.front().t_s, 2.0);
  EXPECT_EQ(b.trim_keep_last_at_or_before(3.0, t), 1);  // keeps 3 (== horizon)
  EXPECT_EQ(b.front().t_s, 3.0);
  EXPECT_EQ(b.trim_keep_last_at_or_before(100.0, t), 2);  // always keeps the newest
  EXPECT_EQ(b.size(), 1);
  EXPECT_EQ(b.front().t_s, 5.0);
  // The trimmed buffer still brackets anything at or after the horizon.
  GpsFix g;
  g.t_s = 7.0;
  b.push_back(g);
  EXPECT_TRUE(find_bracket(b.data(), b.size(), 6.0, kNoGapLimit).ok());
}

}  // namespace
}  // namespace calib
