#include "calib/sim/dds/operator_process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <thread>
#include <type_traits>
#include <vector>

#include "calib/dds/node.hpp"
#include "calib/dds/security.hpp"

extern char** environ;

namespace calib::sil {

static_assert(std::is_trivially_copyable_v<calib_msg_CalibrationConfig> &&
                  std::is_trivially_copyable_v<calib_msg_MarkerCatalogue>,
              "the set-up goes through a pipe as bytes: fixed-size topics only");

namespace {
bool write_all(int fd, const void* p, std::size_t n) {
  const auto* c = static_cast<const char*>(p);
  while (n > 0) {
    const ssize_t w = ::write(fd, c, n);
    if (w <= 0) return false;
    c += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}
bool read_all(int fd, void* p, std::size_t n) {
  auto* c = static_cast<char*>(p);
  while (n > 0) {
    const ssize_t r = ::read(fd, c, n);
    if (r <= 0) return false;
    c += r;
    n -= static_cast<std::size_t>(r);
  }
  return true;
}
}  // namespace

void OperatorProcess::start(const std::string& exe, int domain, const std::string& security_dir,
                            const calib_msg_CalibrationConfig& cfg, const calib_msg_MarkerCatalogue& cat) {
  stop();
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error("operator process: pipe failed");
  const std::string dom = std::to_string(domain);
  std::vector<const char*> argv{exe.c_str(), "--operator-stdin", "--domain", dom.c_str(),
                                "--security", security_dir.c_str(), nullptr};
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fds[0], STDIN_FILENO);
  const int rc = posix_spawn(&pid_, exe.c_str(), &fa, nullptr, const_cast<char* const*>(argv.data()), environ);
  posix_spawn_file_actions_destroy(&fa);
  ::close(fds[0]);
  to_child_ = fds[1];
  done_ = false;
  if (rc != 0) {
    pid_ = -1;
    stop();
    throw std::runtime_error("cannot start the operator process " + exe);
  }
  // Its stdin stays open (the pipe's write end) for as long as the run lasts.
  const sighandler_t old = signal(SIGPIPE, SIG_IGN);
  const bool sent = write_all(to_child_, &cfg, sizeof cfg) && write_all(to_child_, &cat, sizeof cat);
  signal(SIGPIPE, old);
  if (!sent) throw std::runtime_error("cannot hand the run set-up to the operator process");
}

void OperatorProcess::poll() {
  if (pid_ <= 0 || done_) return;
  int st = 0;
  if (waitpid(pid_, &st, WNOHANG) == pid_) {
    done_ = true;
    status_ = st;
  }
}

bool OperatorProcess::running() {
  poll();
  return pid_ > 0 && !done_;
}

bool OperatorProcess::failed() {
  poll();
  return done_ && !(WIFEXITED(status_) && WEXITSTATUS(status_) == 0);
}

void OperatorProcess::stop() {
  if (to_child_ >= 0) ::close(to_child_);
  to_child_ = -1;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (running() && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (running()) {
    ::kill(pid_, SIGKILL);
    (void)waitpid(pid_, &status_, 0);
  }
  pid_ = -1;
  done_ = false;
}

int run_operator_stdin(int domain, const std::string& security_dir) {
  auto cfg = std::make_unique<calib_msg_CalibrationConfig>();
  auto cat = std::make_unique<calib_msg_MarkerCatalogue>();
  if (!read_all(STDIN_FILENO, cfg.get(), sizeof *cfg) || !read_all(STDIN_FILENO, cat.get(), sizeof *cat)) {
    std::fprintf(stderr, "calib-sim operator: no run set-up on stdin\n");
    return 1;
  }
  dds::Participant p;
  const dds::SecurityIdentity id{security_dir.c_str(), dds::SecurityRole::kOperator};
  dds_return_t rc = dds::create_participant(static_cast<dds_domainid_t>(domain), id, p);
  if (rc != DDS_RETCODE_OK) {
    std::fprintf(stderr, "calib-sim operator: cannot create the operator participant on domain %d: %s\n", domain,
                 dds_strretcode(rc));
    return 1;
  }
  dds::WriterPort<calib_msg_CalibrationConfig> w_cfg;
  dds::WriterPort<calib_msg_MarkerCatalogue> w_cat;
  rc = dds::create_ports(p, w_cfg, w_cat);
  if (rc == DDS_RETCODE_OK) rc = w_cat.write(*cat);
  if (rc == DDS_RETCODE_OK) rc = w_cfg.write(*cfg);
  if (rc != DDS_RETCODE_OK) {
    std::fprintf(stderr, "calib-sim operator: cannot publish the run set-up: %s\n", dds_strretcode(rc));
    return 1;
  }
  char c = 0;
  while (::read(STDIN_FILENO, &c, 1) > 0) {
  }
  (void)w_cfg.writer.wait_for_acks(DDS_SECS(1));
  (void)w_cat.writer.wait_for_acks(DDS_SECS(1));
  return 0;
}

}  // namespace calib::sil
