// calib-task's node in-process: a lock-step run of the Table 3 scenario over
// DDS (the sim side is LockStepPlayer, in the same process, another
// participant) with the global C++ allocation functions replaced by counting
// ones. Our per-tick code must not call operator new once - the flight rule
// "no heap in the loop after start": counted on the node's thread inside
// run() and, since the tick is processed in the tick reader's data-available
// listener (the default, TaskNodeOptions::tick_in_listener), on Cyclone's
// receive thread inside the listener's body (TaskNodeOptions::listener_scope
// brackets it); the loop-mode run counts the node's thread only, as before. Cyclone is C
// and allocates with malloc internally; those calls are counted too (by
// interposing malloc) and reported, not asserted: they are the library's.
// The final estimate must equal the in-process replay bit for bit. The
// latency trace is on (calib/dds/trace.hpp): its stamps allocate nothing either.
// Own executable, because the replacements are global.
#include <gtest/gtest.h>

#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

#include <atomic>
#include <bit>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <thread>
#include <unistd.h>

#include "calib/app/task_node.hpp"
#include "calib/dds/environment.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/dds/lockstep_player.hpp"
#include "calib/sim/dds/sil_run.hpp"

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
}

namespace {
// Counting is switched on per thread (the node's thread in run(), Cyclone's
// receive thread inside the listener's body); the counts are the sum over them.
thread_local bool t_counting = false;
std::atomic<long> g_news{0};
std::atomic<long> g_mallocs{0};
std::atomic<long> g_listener_calls{0};

void* counted_new(std::size_t n, std::size_t align) {
  if (t_counting) ++g_news;
  if (n == 0) n = 1;
  if (align <= alignof(std::max_align_t)) return __libc_malloc(n);
  return std::aligned_alloc(align, (n + align - 1) / align * align);
}
}  // namespace

extern "C" {
void* malloc(std::size_t n) {
  if (t_counting) ++g_mallocs;
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  if (t_counting) ++g_mallocs;
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  if (t_counting) ++g_mallocs;
  return __libc_realloc(p, n);
}
}

void* operator new(std::size_t n) {
  void* p = counted_new(n, alignof(std::max_align_t));
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return counted_new(n, alignof(std::max_align_t)); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return counted_new(n, alignof(std::max_align_t));
}
void* operator new(std::size_t n, std::align_val_t a) {
  void* p = counted_new(n, static_cast<std::size_t>(a));
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace calib {
namespace {

app::TaskNode g_node;       // static storage, as in calib-task: the default (listener) mode
app::TaskNode g_loop_node;  // --tick-in-loop
dds::LatencyTrace g_trace;  // as calib-task's with CALIB_DDS_TRACE

void listener_scope(bool entering) {
  t_counting = entering;
  if (entering) ++g_listener_calls;
}

// A whole Table 3 run through `node` on `domain`, with operator new counted
// on the node's thread inside run() and inside the listener's body.
void run_without_heap(app::TaskNode& node, int domain, bool in_listener) {
  const std::string tag = "noheap-" + std::to_string(getpid()) + "-" + std::to_string(domain);
  setenv("CALIB_DDS_TAG", tag.c_str(), 1);
  dds::ensure_cyclone_config();
  g_news = 0;
  g_mallocs = 0;
  g_listener_calls = 0;
  g_trace.clear();

  const sil::SilRun run = sil::make_sil_run(sil::SilOptions{});
  app::TaskNodeOptions opt;
  opt.domain = domain;
  opt.idle_timeout_s = 60.0;
  opt.verbose = false;
  opt.tick_in_listener = in_listener;
  opt.listener_scope = &listener_scope;
  // With warm restart on: the checkpoint saved after every tick allocates nothing either.
  const std::string checkpoint = ::testing::TempDir() + tag + ".checkpoint";
  std::remove(checkpoint.c_str());
  opt.checkpoint_path = checkpoint.c_str();
  // With the latency trace on: its stamps allocate nothing either.
  opt.trace = &g_trace;
  ASSERT_TRUE(node.init(opt));

  dds::SignalWatcher no_signals;  // never started: the run ends by SimTick.last
  app::ExitReason why = app::ExitReason::kError;
  std::thread node_thread([&] {
    t_counting = true;
    why = node.run(no_signals);
    t_counting = false;
  });

  {
    // The player in its loop mode (its default), not ack-listener mode: Cyclone
    // delivers a sample to a reader of the same process inside dds_write, so
    // the player's ack listener would run inside the task's tick listener.
    sil::LockStepPlayer player(domain);
    player.start_run(run);
    ASSERT_EQ(player.wait_ready(30.0), sil::LockStepPlayer::Wait::kOk) << player.readiness();
    for (std::size_t k = 0; k < player.tick_count(); ++k) {
      ASSERT_TRUE(player.publish_samples(k));
      ASSERT_TRUE(player.publish_tick(k));
      ASSERT_EQ(player.wait_ack(static_cast<std::uint32_t>(k + 1), 10.0), sil::LockStepPlayer::Wait::kOk) << k;
      ASSERT_EQ(player.last_ack_status(), calib_msg_ACK_OK) << k;
    }
  }
  node_thread.join();
  const long news = g_news, mallocs = g_mallocs, listener_calls = g_listener_calls;
  EXPECT_EQ(why, app::ExitReason::kEndOfRun);
  EXPECT_EQ(news, 0) << "operator new called by the task's per-tick code";
  // The listener's body is where the ticks were processed (and so counted), or nowhere in loop mode.
  if (in_listener) {
    EXPECT_GE(listener_calls, static_cast<long>(run.ticks.size()));
  } else {
    EXPECT_EQ(listener_calls, 0);
  }
  EXPECT_EQ(node.link().checkpoint_writes, run.ticks.size());
  EXPECT_EQ(node.link().checkpoint_write_errors, 0u);
  std::size_t acks_stamped = 0, ticks_delivered = 0;
  for (std::uint32_t i = 0; i < g_trace.size(); ++i) {
    acks_stamped += g_trace.at(i).point == dds::TracePoint::kTaskAckWritten ? 1 : 0;
    ticks_delivered += g_trace.at(i).point == dds::TracePoint::kTaskTickDelivered ? 1 : 0;
  }
  EXPECT_EQ(g_trace.dropped(), 0u);
  EXPECT_EQ(acks_stamped, run.ticks.size());
  // Every tick, and at most one more data-available: the sim's tick writer
  // going away at the end (an unregistration, no data).
  EXPECT_GE(ticks_delivered, run.ticks.size());
  EXPECT_LE(ticks_delivered, run.ticks.size() + 1);
  std::remove(checkpoint.c_str());
  std::printf("[ info ] %s mode, %zu ticks: %ld malloc/calloc/realloc calls inside Cyclone on the counted threads "
              "(%.1f per tick), 0 operator new; %ld listener calls\n",
              in_listener ? "listener" : "loop", run.ticks.size(), mallocs,
              static_cast<double>(mallocs) / static_cast<double>(run.ticks.size()), listener_calls);

  const OnboardConfig onboard = make_onboard_config(sim::sensor_noise(run.cfg), run.v.camera_model, run.v.C_EK_model);
  const ground::ReplayResult ref = ground::replay_task(run.v, ground::task_config_for(run.v, onboard, sim::sensor_noise(run.cfg)));
  const CalibrationEstimate& e = node.task().estimate();
  EXPECT_EQ(e.sequence, ref.estimate.sequence);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(e.theta_hat(i)), std::bit_cast<std::uint64_t>(ref.estimate.theta_hat(i)));
  }
  EXPECT_EQ(node.link().ticks_incomplete, 0u);
}

TEST(TaskNodeNoHeap, LockStepRunWithoutOperatorNewInTheLoop) { run_without_heap(g_node, 165, true); }

TEST(TaskNodeNoHeap, LoopModeRunWithoutOperatorNewInTheLoop) { run_without_heap(g_loop_node, 218, false); }

}  // namespace
}  // namespace calib
