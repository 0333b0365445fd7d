#include "calib/dds/environment.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "calib/common/build_info.hpp"


namespace calib::dds {

namespace {
bool g_from_user = false;
char g_path[4096];
char g_uri[4200];
char g_error[4400];

constexpr char kFileScheme[] = "file://";

// Checks one file of the list; path is not NUL-terminated (length n).
bool check_file(const char* path, std::size_t n, char* why, std::size_t why_size) {
  char name[4096];
  if (n == 0 || n >= sizeof name) {
    std::snprintf(why, why_size, "CYCLONEDDS_URI names an empty or over-long file name");
    return false;
  }
  std::memcpy(name, path, n);
  name[n] = '\0';
  const int fd = open(name, O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    std::snprintf(why, why_size, "DDS config '%s' (CYCLONEDDS_URI): cannot open: %s", name, std::strerror(errno));
    return false;
  }
  struct stat st {};
  const char* problem = nullptr;
  char byte = 0;
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    problem = "not a regular file";
  } else if (read(fd, &byte, 1) != 1) {
    problem = "empty or unreadable";
  }
  (void)close(fd);
  if (problem == nullptr) return true;
  std::snprintf(why, why_size, "DDS config '%s' (CYCLONEDDS_URI): %s", name, problem);
  return false;
}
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

bool check_cyclone_uri(const char* uri, char* why, std::size_t why_size) {
  if (uri == nullptr || uri[0] == '\0') {
    std::snprintf(why, why_size, "CYCLONEDDS_URI is not set");
    return false;
  }
  const char* p = uri;
  while (*p != '\0') {
    while (*p == ',' || *p == ' ' || *p == '\t' || *p == '\n') ++p;
    if (*p == '\0') break;
    if (*p == '<') return true;  // inline XML to the end: it may itself contain commas
    const char* end = std::strchr(p, ',');
    if (end == nullptr) end = p + std::strlen(p);
    const char* last = end;
    while (last > p && (last[-1] == ' ' || last[-1] == '\t' || last[-1] == '\n')) --last;
    const std::size_t scheme = sizeof kFileScheme - 1;
    const char* path = std::strncmp(p, kFileScheme, scheme) == 0 ? p + scheme : p;
    const bool expanded_by_cyclone = std::strstr(p, "${") != nullptr && std::strstr(p, "${") < end;
    if (!expanded_by_cyclone && !check_file(path, static_cast<std::size_t>(last - path), why, why_size)) return false;
    p = end;
  }
  return true;
}

const char* cyclone_config_error() {
  return check_cyclone_uri(std::getenv("CYCLONEDDS_URI"), g_error, sizeof g_error) ? nullptr : g_error;
}

}  // namespace calib::dds
