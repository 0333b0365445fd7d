#include <climits>
#include <cstdlib>
#include <unistd.h>

#include <cstdio>
#include <cstring>

#include "calib/common/build_info.hpp"

#ifndef CALIB_SOURCE_DIR
#error "CALIB_SOURCE_DIR (the source tree) must be defined by the build"
#endif
#ifndef CALIB_INSTALL_DATA_REL
#error "CALIB_INSTALL_DATA_REL (PREFIX/share/calib relative to PREFIX/bin) must be defined by the build"
#endif

namespace calib {

namespace {

struct DataDirs {
  char config[4096]{};
  char scenarios[4096]{};
};

bool readable(const char* dir, const char* file) {
  char path[4096];
  const int n = std::snprintf(path, sizeof path, "%s/%s", dir, file);
  return n > 0 && n < static_cast<int>(sizeof path) && access(path, R_OK) == 0;
}

// The installed data directory of the running program, or false.
bool installed_data_dir(char* out, std::size_t size) {
  char exe[4096];
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n <= 0) return false;
  exe[n] = '\0';
  char* slash = std::strrchr(exe, '/');
  if (slash == nullptr) return false;
  *slash = '\0';
  char joined[4096];
  const int m = std::snprintf(joined, sizeof joined, "%s/%s", exe, CALIB_INSTALL_DATA_REL);
  if (m <= 0 || m >= static_cast<int>(sizeof joined)) return false;
  // realpath into a caller buffer of PATH_MAX: "PREFIX/share/calib", not "PREFIX/bin/../share/calib".
  char resolved[PATH_MAX];
  if (realpath(joined, resolved) == nullptr) return false;
  const int k = std::snprintf(out, size, "%s", resolved);
  return k > 0 && static_cast<std::size_t>(k) < size && readable(out, "config/cyclonedds.xml");
}

const DataDirs& dirs() {
  static DataDirs d;
  static bool resolved = false;
  if (!resolved) {
    char share[4000];  // leaves room for the sub-folder names in DataDirs
    if (installed_data_dir(share, sizeof share)) {
      std::snprintf(d.config, sizeof d.config, "%s/config", share);
      std::snprintf(d.scenarios, sizeof d.scenarios, "%s/scenarios", share);
    } else {
      std::snprintf(d.config, sizeof d.config, "%s/config", CALIB_SOURCE_DIR);
      std::snprintf(d.scenarios, sizeof d.scenarios, "%s/sim/scenarios", CALIB_SOURCE_DIR);
    }
    resolved = true;
  }
  return d;
}

}  // namespace

const char* config_dir() { return dirs().config; }
const char* scenario_dir() { return dirs().scenarios; }

}  // namespace calib
