#include "calib/dds/environment.hpp"

#include <dirent.h>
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
// A config carrying this mark names a non-loopback interface: it may only be
// loaded inside a network namespace a test made (tests/rig/cyclonedds-rig.xml).
constexpr char kNamespaceOnlyMark[] = "calib:network-namespace-only";

// True unless this process sees a test's namespace: exactly `lo` and the one
// interface CALIB_RIG_INTERFACE names (the veth end the test put there), and,
// where pid 1's namespace can be read, not pid 1's.
bool in_initial_network_namespace() {
  char self[64] = {};
  char init[64] = {};
  if (readlink("/proc/self/ns/net", self, sizeof self - 1) > 0 &&
      readlink("/proc/1/ns/net", init, sizeof init - 1) > 0 && std::strcmp(self, init) == 0) {
    return true;
  }
  const char* rig = std::getenv("CALIB_RIG_INTERFACE");
  DIR* d = opendir("/sys/class/net");
  if (rig == nullptr || rig[0] == '\0' || d == nullptr) {
    if (d != nullptr) (void)closedir(d);
    return true;
  }
  bool other = false;
  int seen = 0;
  while (const dirent* e = readdir(d)) {
    if (e->d_name[0] == '.') continue;
    ++seen;
    if (std::strcmp(e->d_name, "lo") != 0 && std::strcmp(e->d_name, rig) != 0) other = true;
  }
  (void)closedir(d);
  return other || seen != 2;
}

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
  char head[4096] = {};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    problem = "not a regular file";
  } else if (read(fd, head, sizeof head - 1) <= 0) {
    problem = "empty or unreadable";
  } else if (std::strstr(head, kNamespaceOnlyMark) != nullptr && in_initial_network_namespace()) {
    problem = "is for a test's own network namespaces only (it names a non-loopback interface), not this machine's network";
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
