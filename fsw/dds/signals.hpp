#pragma once
// Clean shutdown on SIGINT / SIGTERM for a waitset loop, without doing DDS
// calls in a signal handler: the signals are blocked in every thread and one
// watcher thread takes them with sigwait() and triggers a guard condition
// attached to the loop's waitset.
//
//   SignalWatcher::block();         // first, before DDS creates its threads
//   ... create participant, waitset, guard; attach guard ...
//   SignalWatcher w; w.start(guard.get());
//   loop: waitset wait; if (w.requested()) break;
//   w.stop();                       // before deleting the guard
#include <atomic>
#include <pthread.h>
#include <signal.h>

#include <dds/dds.h>

namespace calib::dds {

class SignalWatcher {
 public:
  SignalWatcher() = default;
  ~SignalWatcher() { stop(); }
  SignalWatcher(const SignalWatcher&) = delete;
  SignalWatcher& operator=(const SignalWatcher&) = delete;

  // Blocks SIGINT and SIGTERM in the calling thread (and so in every thread it
  // creates afterwards). Returns false if pthread_sigmask failed.
  static bool block();

  // Starts the watcher thread. guard may be 0 (then only requested() reports).
  bool start(dds_entity_t guard);
  // Stops and joins the watcher thread (idempotent).
  void stop();

  [[nodiscard]] bool requested() const { return signal_.load() != 0; }
  [[nodiscard]] int signal_number() const { return signal_.load(); }

 private:
  static void* run(void* self);

  pthread_t thread_{};
  bool running_{false};
  std::atomic<int> signal_{0};
  std::atomic<bool> stopping_{false};
  dds_entity_t guard_{0};
};

}  // namespace calib::dds
