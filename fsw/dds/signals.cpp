#include "calib/dds/signals.hpp"

namespace calib::dds {

namespace {
sigset_t shutdown_set() {
  sigset_t s;
  sigemptyset(&s);
  sigaddset(&s, SIGINT);
  sigaddset(&s, SIGTERM);
  return s;
}
}  // namespace

bool SignalWatcher::block() {
  const sigset_t s = shutdown_set();
  return pthread_sigmask(SIG_BLOCK, &s, nullptr) == 0;
}

bool SignalWatcher::start(dds_entity_t guard) {
  if (running_) return true;
  guard_ = guard;
  stopping_.store(false);
  running_ = pthread_create(&thread_, nullptr, &SignalWatcher::run, this) == 0;
  return running_;
}

void SignalWatcher::stop() {
  if (!running_) return;
  stopping_.store(true);
  (void)pthread_kill(thread_, SIGTERM);  // blocked everywhere: delivered to the thread's sigwait
  (void)pthread_join(thread_, nullptr);
  running_ = false;
}

void* SignalWatcher::run(void* self_ptr) {
  auto* self = static_cast<SignalWatcher*>(self_ptr);
  const sigset_t s = shutdown_set();
  for (;;) {
    int sig = 0;
    if (sigwait(&s, &sig) != 0) continue;
    if (self->stopping_.load()) break;
    self->signal_.store(sig);
    if (self->guard_ > 0) (void)dds_set_guardcondition(self->guard_, true);
  }
  return nullptr;
}

}  // namespace calib::dds
