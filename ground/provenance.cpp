#include "calib/ground/provenance.hpp"

#include <cstdio>
#include <ctime>
#include <mutex>

#include "calib/common/build_info.hpp"

namespace calib::ground {

namespace {

struct Invocation {
  std::string program;
  std::string command_line;
  std::chrono::system_clock::time_point started_utc{std::chrono::system_clock::now()};
  std::chrono::steady_clock::time_point started{std::chrono::steady_clock::now()};
};

std::mutex g_mutex;

Invocation& invocation() {
  static Invocation inv;  // the start: the first use, unless record_invocation sets it
  return inv;
}

bool is_safe(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
         std::string_view("_-+=./,:@%").find(c) != std::string_view::npos;
}

}  // namespace

std::string shell_quoted(const std::string& arg) {
  bool safe = !arg.empty();
  bool control = false;
  for (const char c : arg) {
    safe = safe && is_safe(c);
    control = control || static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
  }
  if (safe) return arg;
  std::string out;
  if (!control) {
    out = "'";
    for (const char c : arg) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
  }
  out = "$'";
  for (const char c : arg) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\\' || c == '\'') {
      out += '\\';
      out += c;
    } else if (u < 0x20 || u == 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", u);
      out += b;
    } else {
      out += c;
    }
  }
  return out + "'";
}

std::string iso8601_utc(std::chrono::system_clock::time_point t) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count();
  const std::time_t s = static_cast<std::time_t>(ms / 1000);  // after 1970: no negative remainder
  const long long frac = ms % 1000;
  std::tm tm{};
  gmtime_r(&s, &tm);
  char b[96];  // room for any int fields (the compiler checks)
  std::snprintf(b, sizeof b, "%04d-%02d-%02dT%02d:%02d:%02d.%03lldZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, frac);
  return b;
}

void record_invocation(int argc, const char* const* argv) {
  const std::lock_guard<std::mutex> lock(g_mutex);
  Invocation& inv = invocation();
  inv.started_utc = std::chrono::system_clock::now();
  inv.started = std::chrono::steady_clock::now();
  inv.command_line.clear();
  inv.program.clear();
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i] != nullptr ? argv[i] : "";
    if (i == 0) inv.program = a.substr(a.find_last_of('/') + 1);
    if (i > 0) inv.command_line += ' ';
    inv.command_line += shell_quoted(a);  // (not " " + ...: GCC 12 -O3 warns, -Wrestrict, a known false positive)
  }
}

Provenance provenance(const sim::ScenarioSource& scenario) {
  const std::lock_guard<std::mutex> lock(g_mutex);
  const Invocation& inv = invocation();
  Provenance p;
  p.program = inv.program;
  p.version = calib::version();
  p.git_describe = calib::git_describe();
  p.git_hash = calib::git_hash();
  p.command_line = inv.command_line;
  p.scenario_file = scenario.file;
  p.scenario_sha256 = scenario.sha256;
  p.started_utc = iso8601_utc(inv.started_utc);
  p.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - inv.started).count();
  return p;
}

nlohmann::json to_json(const Provenance& p) {
  return {{"program", p.program},         {"version", p.version},
          {"git_describe", p.git_describe}, {"git_hash", p.git_hash},
          {"command_line", p.command_line}, {"scenario_file", p.scenario_file},
          {"scenario_sha256", p.scenario_sha256}, {"started_utc", p.started_utc},
          {"wall_s", p.wall_s}};
}

std::string csv_comments(const Provenance& p, const CsvNotes& notes) {
  char wall[32];
  std::snprintf(wall, sizeof wall, "%.3f", p.wall_s);
  const CsvNotes record{{"program", p.program},
                        {"version", p.version},
                        {"git_describe", p.git_describe},
                        {"git_hash", p.git_hash},
                        {"command_line", p.command_line},
                        {"scenario_file", p.scenario_file},
                        {"scenario_sha256", p.scenario_sha256},
                        {"started_utc", p.started_utc},
                        {"wall_s", wall}};
  std::string out;
  for (const CsvNotes* list : {&record, &notes}) {
    for (const auto& [key, value] : *list) {
      std::string v = value;
      for (char& c : v) {
        if (c == '\n' || c == '\r') c = ' ';  // one line per key, whatever a note holds
      }
      out += "# " + key + ": " + v + "\n";
    }
  }
  return out;
}

}  // namespace calib::ground
