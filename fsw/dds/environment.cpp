#include "calib/dds/environment.hpp"

#include <cstdio>
#include <cstdlib>

#include "calib/common/build_info.hpp"


namespace calib::dds {

namespace {
bool g_from_user = false;
char g_path[4096];
char g_uri[4200];
}  // namespace

const char* repo_cyclone_config_path() {
  if (g_path[0] == '\0') std::snprintf(g_path, sizeof g_path, "%s/cyclonedds.xml", config_dir());
  return g_path;
}

const char* ensure_cyclone_config() {
  const char* cur = std::getenv("CYCLONEDDS_URI");
  if (cur != nullptr && cur[0] != '\0') {
    g_from_user = true;
    return cur;
  }
  std::snprintf(g_uri, sizeof g_uri, "file://%s", repo_cyclone_config_path());
  (void)setenv("CYCLONEDDS_URI", g_uri, 1);
  const char* now = std::getenv("CYCLONEDDS_URI");
  return now != nullptr ? now : g_uri;
}

bool cyclone_config_from_user() { return g_from_user; }

}  // namespace calib::dds
