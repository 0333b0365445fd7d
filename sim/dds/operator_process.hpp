#pragma once
// The `operator` role of a secure SIL run (docs/security.md): the only
// participant allowed to write the run set-up (CalibrationConfig and
// MarkerCatalogue). It runs in a process of its own because Cyclone 0.10's
// builtin access-control plugin keeps ONE local permissions document per
// domain and process (ACCESS_CONTROL_USE_ONE_PERMISSION in its source): a
// second participant with other permissions in the same process gets the
// first one's rights.
//
// The process is calib-sim itself (`calib-sim --operator-stdin`): the player
// starts it per run and writes both samples, which have a fixed size
// (calib_topics.idl), to its stdin; it publishes them (transient-local) with
// the operator identity and keeps them available until its stdin closes,
// i.e. until the player ends the run or dies.
#include <sys/types.h>

#include <string>

#include "calib_topics.h"

namespace calib::sil {

class OperatorProcess {
 public:
  OperatorProcess() = default;
  ~OperatorProcess() { stop(); }
  OperatorProcess(const OperatorProcess&) = delete;
  OperatorProcess& operator=(const OperatorProcess&) = delete;

  // Starts `exe --operator-stdin --domain D --security DIR` and hands it the
  // set-up. Throws std::runtime_error if it cannot be started.
  void start(const std::string& exe, int domain, const std::string& security_dir,
             const calib_msg_CalibrationConfig& cfg, const calib_msg_MarkerCatalogue& cat);
  // False once the process has exited (then failed() tells whether with an error).
  [[nodiscard]] bool running();
  [[nodiscard]] bool failed();
  // Closes its stdin and waits (bounded, then SIGKILL) for it to end.
  void stop();

 private:
  void poll();
  pid_t pid_{-1};
  int to_child_{-1};
  bool done_{false};
  int status_{0};
};

// The body of `calib-sim --operator-stdin`: reads the set-up from stdin,
// publishes it as role `operator` of security_dir, waits for stdin to close.
// Exit code 0, or 1 if the set-up could not be read or published (the reason
// is printed).
int run_operator_stdin(int domain, const std::string& security_dir);

}  // namespace calib::sil
