// calib-task: the flight calibration task as a DDS process (fsw/app/task_node.hpp).
//
//   calib-task [--domain N] [--security DIR] [--idle-timeout-s S] [--stall-s S]
//              [--sample-wait-s S] [--health-period-s S] [--linger-s S] [--heap-reserve-mb N]
//              [--serve] [--tick-in-loop] [--quiet]
//
// Exit codes: 0 end of run or SIGINT/SIGTERM, 1 DDS or setup error (also a
// participant refused by DDS Security, a heap that cannot be reserved), 2 bad
// arguments, 3 idle timeout (no tick for --idle-timeout-s).
//
// Its configuration (camera model f*, C*_EK, Earth orientation, tracker count,
// sensor noise specification) and the known-marker catalogue come over DDS
// from the sim (transient-local topics calib_config and calib_catalogue), so
// the process itself is scenario independent. Flight rules: no exceptions, no
// heap in the loop; argument parsing is hand-written for that reason.
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "calib/app/heap_reservation.hpp"
#include "calib/app/task_node.hpp"
#include "calib/common/build_info.hpp"
#include "calib/dds/environment.hpp"
#include "calib/dds/security.hpp"
#include "calib/dds/signals.hpp"

namespace {

// Static storage: the task and its buffers are a few hundred kB.
calib::app::TaskNode g_node;
// CALIB_DDS_TRACE=FILE: the stamps of the tick's path (fsw/dds/trace.hpp), written to FILE at exit.
calib::dds::LatencyTrace g_trace;

void usage(std::FILE* f) {
  std::fputs(
      "Usage: calib-task [options]       (each value as '--name value' or '--name=value')\n"
      "  --domain N           DDS domain id (default 0)\n"
      "  --security DIR       DDS Security with the role 'task' of the PKI in DIR (docs/security.md);\n"
      "                       default $CALIB_DDS_SECURITY; unset or empty: plain (no security)\n"
      "  --idle-timeout-s S   exit (code 3) when no tick came for S seconds; 0 = never (default 60)\n"
      "  --stall-s S          report the link as stalled after S s without a tick mid-run (default 2)\n"
      "  --sample-wait-s S    bound of the wait for a tick's samples (default 5)\n"
      "  --health-period-s S  publish health at least every S s (default 1)\n"
      "  --linger-s S         after the end of the run keep serving S s before exiting (default 0)\n"
      "  --serve              do not exit at the end of a run; wait for the next one\n"
      "  --checkpoint FILE    warm restart: save the whole state to FILE after every tick (temporary file,\n"
      "                       fsync, rename) and resume from it at start when the sim still plays its run;\n"
      "                       a truncated, corrupt or other-version FILE is reported and refused (cold start).\n"
      "                       Default: none (docs/reliability.md \"Warm restart\")\n"
      "  --heap-reserve-mb N  take N MB of heap at start, every page written, and keep it: Cyclone's\n"
      "                       allocations then reuse resident pages instead of growing the process\n"
      "                       (one malloc arena for all threads; docs/reliability.md \"Soak\"). 0 = glibc's\n"
      "                       defaults; at most 1024 (default 8)\n"
      "  --tick-in-loop       process each tick in the waitset loop's thread instead of the tick reader's\n"
      "                       data-available listener on Cyclone's receive thread (the default; same\n"
      "                       results, one thread hand-off more per tick: docs/dds.md \"Latency\")\n"
      "  --quiet              no progress lines\n"
      "  --version            print the version and git state, then exit\n"
      "Environment: CYCLONEDDS_URI (default: the repository's loopback config; refused if it cannot be read),\n"
      "  CALIB_DDS_TAG (discovery tag), CALIB_DDS_SECURITY (default of --security),\n"
      "  CALIB_TASK_CRASH_AT (test hook, for the restart tests: centroid:K kills this process with SIGKILL on\n"
      "  receiving the run's K-th centroid batch; TICK:stepped and TICK:saved after stepping tick seq TICK, before\n"
      "  and after saving its checkpoint), CALIB_DDS_TRACE=FILE (latency trace of the tick's path, written to\n"
      "  FILE at exit; docs/performance.md \"DDS path breakdown\").\n"
      "Exit codes: 0 end of run or SIGINT/SIGTERM; 1 DDS or set-up error (an unreadable config, a participant\n"
      "  refused by DDS Security, a heap that cannot be reserved); 2 bad arguments; 3 idle timeout.\n",
      f);
}

bool parse_double(const char* s, double lo, double hi, double& out) {
  if (s == nullptr) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s, &end);
  if (errno != 0 || end == s || *end != '\0' || !(v >= lo && v <= hi)) return false;
  out = v;
  return true;
}

bool parse_int(const char* s, long lo, long hi, long& out) {
  if (s == nullptr) return false;
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s, &end, 10);
  if (errno != 0 || end == s || *end != '\0' || v < lo || v > hi) return false;
  out = v;
  return true;
}

// The options that take a number in [lo, hi].
struct DoubleOption {
  const char* name;
  double lo, hi;
  double calib::app::TaskNodeOptions::*field;
};
constexpr DoubleOption kDoubleOptions[] = {
    {"--idle-timeout-s", 0.0, 1e6, &calib::app::TaskNodeOptions::idle_timeout_s},
    {"--stall-s", 0.01, 1e6, &calib::app::TaskNodeOptions::stall_s},
    {"--sample-wait-s", 0.0, 1e6, &calib::app::TaskNodeOptions::sample_wait_s},
    {"--health-period-s", 0.01, 1e6, &calib::app::TaskNodeOptions::health_period_s},
    {"--linger-s", 0.0, 1e6, &calib::app::TaskNodeOptions::linger_s},
};

// One command-line argument: "--name value" (the value is the next argument)
// or "--name=value".
struct Argument {
  char name[32]{};
  const char* value{nullptr};  // the value, or nullptr if there is none
  bool inline_value{false};    // "--name=value"
};

Argument split_argument(int argc, char** argv, int i) {
  Argument arg;
  const char* a = argv[i];
  const char* eq = std::strncmp(a, "--", 2) == 0 ? std::strchr(a, '=') : nullptr;
  const std::size_t n = eq != nullptr ? static_cast<std::size_t>(eq - a) : std::strlen(a);
  if (n >= sizeof arg.name) return arg;  // no option is that long: name stays empty, refused
  std::memcpy(arg.name, a, n);
  arg.inline_value = eq != nullptr;
  arg.value = eq != nullptr ? eq + 1 : (i + 1 < argc ? argv[i + 1] : nullptr);
  return arg;
}

// The process's options: the node's and the heap it takes at start.
struct ProcessOptions {
  calib::app::TaskNodeOptions node;
  long heap_reserve_mb{8};
};

// Parses argv[i] (and its value: after '=', or argv[i + 1], then advancing i).
// False on a bad argument.
bool parse_argument(int argc, char** argv, int& i, ProcessOptions& process) {
  calib::app::TaskNodeOptions& opt = process.node;
  const Argument arg = split_argument(argc, argv, i);
  const char* a = arg.name;
  const char* v = arg.value;
  const bool serve = std::strcmp(a, "--serve") == 0;
  const bool in_loop = std::strcmp(a, "--tick-in-loop") == 0;
  if (serve || in_loop || std::strcmp(a, "--quiet") == 0) {
    if (arg.inline_value) return false;  // a flag takes no value
    if (serve) {
      opt.serve = true;
    } else if (in_loop) {
      opt.tick_in_listener = false;
    } else {
      opt.verbose = false;
    }
    return true;
  }
  if (!arg.inline_value) ++i;
  if (std::strcmp(a, "--security") == 0) {
    opt.security.dir = v;
    return v != nullptr;
  }
  if (std::strcmp(a, "--checkpoint") == 0) {
    opt.checkpoint_path = v;
    return v != nullptr && v[0] != '\0';
  }
  if (std::strcmp(a, "--heap-reserve-mb") == 0) return parse_int(v, 0, 1024, process.heap_reserve_mb);
  if (std::strcmp(a, "--domain") == 0) {
    long n = 0;
    if (!parse_int(v, 0, 230, n)) return false;
    opt.domain = static_cast<dds_domainid_t>(n);
    return true;
  }
  for (const DoubleOption& o : kDoubleOptions) {
    if (std::strcmp(a, o.name) == 0) return parse_double(v, o.lo, o.hi, opt.*o.field);
  }
  return false;
}

// CALIB_TASK_CRASH_AT = centroid:K | TICK:stepped | TICK:saved. False if malformed.
bool parse_crash_point(const char* s, calib::app::CrashPoint& out) {
  using Where = calib::app::CrashPoint::Where;
  long k = 0;
  if (std::strncmp(s, "centroid:", 9) == 0) {
    if (!parse_int(s + 9, 1, 100000000, k)) return false;
    out.where = Where::kCentroid;
    out.centroid = static_cast<std::uint32_t>(k);
    return true;
  }
  char* end = nullptr;
  errno = 0;
  const unsigned long tick = std::strtoul(s, &end, 10);
  if (errno != 0 || end == s || *end != ':' || tick == 0 || tick > 0xffffffffUL) return false;
  const char* where = end + 1;
  out.tick = static_cast<std::uint32_t>(tick);
  if (std::strcmp(where, "stepped") == 0) {
    out.where = Where::kStepped;
    return true;
  }
  if (std::strcmp(where, "saved") == 0) {
    out.where = Where::kSaved;
    return true;
  }
  return false;
}

// -1 to go on, otherwise the exit code (--help: 0, a bad argument: 2).
int parse_options(int argc, char** argv, ProcessOptions& opt) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      usage(stdout);
      return 0;
    }
    if (std::strcmp(argv[i], "--version") == 0) {
      std::printf("calib-task %s (%s)\n", calib::version(), calib::git_describe());
      return 0;
    }
    const int at = i;
    if (!parse_argument(argc, argv, i, opt)) {
      const char* v = at + 1 < argc && std::strchr(argv[at], '=') == nullptr ? argv[at + 1] : nullptr;
      std::fprintf(stderr, "calib-task: bad argument '%s%s%s'\n", argv[at], v != nullptr ? " " : "",
                   v != nullptr ? v : "");
      usage(stderr);
      return 2;
    }
  }
  return -1;
}

// --heap-reserve-mb (fsw/app/heap_reservation.hpp), with its start-up line
// (printed unless --quiet). False, reported, if the heap cannot be had.
bool reserve_heap_at_start(long mb, bool verbose) {
  using calib::app::HeapReservation;
  const HeapReservation how = calib::app::reserve_heap(static_cast<std::size_t>(mb) << 20U);
  // The account once at start, whatever is printed: its code is then mapped
  // before the run's end-of-run account (the soak counts page faults).
  const calib::app::HeapAccount at_start = calib::app::heap_account();
  if (how == HeapReservation::kFailed) {
    std::fprintf(stderr, "calib-task: cannot reserve a heap of %ld MB (--heap-reserve-mb)\n", mb);
    return false;
  }
  if (verbose && how == HeapReservation::kReserved) {
    std::printf("calib-task: heap of %ld MB reserved, %zu kB in use\n", mb, at_start.in_use_bytes / 1024);
  } else if (verbose && how == HeapReservation::kUnsupported) {
    std::puts("calib-task: heap not reserved (malloc is not glibc's)");
  }
  return true;
}

int exit_code(calib::app::ExitReason why) {
  switch (why) {
    case calib::app::ExitReason::kEndOfRun:
    case calib::app::ExitReason::kSignal:
      return 0;
    case calib::app::ExitReason::kIdleTimeout:
      return 3;
    case calib::app::ExitReason::kError:
      break;
  }
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  ProcessOptions process;
  calib::app::TaskNodeOptions& opt = process.node;
  opt.security.dir = calib::dds::security_dir_from_env();
  const int parsed = parse_options(argc, argv, process);
  if (parsed >= 0) return parsed;
  // Before Cyclone starts a thread (the arena setting is for threads to come).
  if (!reserve_heap_at_start(process.heap_reserve_mb, opt.verbose)) return 1;
  if (const char* crash = std::getenv("CALIB_TASK_CRASH_AT"); crash != nullptr && crash[0] != '\0') {
    if (!parse_crash_point(crash, opt.crash)) {
      std::fprintf(stderr, "calib-task: bad CALIB_TASK_CRASH_AT '%s' (centroid:K, TICK:stepped, TICK:saved)\n",
                   crash);
      return 2;
    }
  }

  const char* uri = calib::dds::ensure_cyclone_config();
  if (const char* bad = calib::dds::cyclone_config_error()) {
    std::fprintf(stderr, "calib-task: %s\n", bad);
    return 1;
  }
  // Signals are blocked before Cyclone starts its threads; one watcher takes them.
  if (!calib::dds::SignalWatcher::block()) {
    std::fputs("calib-task: cannot block SIGINT/SIGTERM\n", stderr);
    return 1;
  }
  if (opt.verbose) {
    std::printf("calib-task: domain %d, CYCLONEDDS_URI=%s%s%s%s\n", static_cast<int>(opt.domain), uri,
                calib::dds::cyclone_config_from_user() ? " (user)" : " (repository config)",
                opt.security.enabled() ? ", security " : "", opt.security.enabled() ? opt.security.dir : "");
    std::fflush(stdout);
  }
  const char* trace_file = std::getenv("CALIB_DDS_TRACE");
  if (trace_file != nullptr && trace_file[0] != '\0') opt.trace = &g_trace;
  if (!g_node.init(opt)) return 1;
  calib::dds::SignalWatcher signals;
  if (!signals.start(g_node.guard())) {
    std::fputs("calib-task: cannot start the signal watcher\n", stderr);
    return 1;
  }
  const calib::app::ExitReason why = g_node.run(signals);
  signals.stop();
  if (opt.trace != nullptr && !g_trace.write_csv(trace_file)) {
    std::fprintf(stderr, "calib-task: cannot write the trace %s\n", trace_file);
    return 1;
  }
  return exit_code(why);
}
