#include "calib/dds/environment.hpp"

#include <cstdio>
#include <cstdlib>

#ifndef CALIB_CYCLONEDDS_CONFIG
#error "CALIB_CYCLONEDDS_CONFIG (absolute path of config/cyclonedds.xml) must be defined by the build"
#endif

namespace calib::dds {

namespace {
bool g_from_user = false;
char g_uri[4096];
}  // namespace

const char* repo_cyclone_config_path() { return CALIB_CYCLONEDDS_CONFIG; }

const char* ensure_cyclone_config() {
  const char* cur = std::getenv("CYCLONEDDS_URI");
  if (cur != nullptr && cur[0] != '\0') {
    g_from_user = true;
    return cur;
  }
  std::snprintf(g_uri, sizeof g_uri, "file://%s", CALIB_CYCLONEDDS_CONFIG);
  (void)setenv("CYCLONEDDS_URI", g_uri, 1);
  const char* now = std::getenv("CYCLONEDDS_URI");
  return now != nullptr ? now : g_uri;
}

bool cyclone_config_from_user() { return g_from_user; }

}  // namespace calib::dds
