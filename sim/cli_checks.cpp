#include "calib/sim/cli_checks.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>

namespace calib::sim {

CLI::Validator finite_in(double lo, double hi) {
  std::ostringstream range;
  range << "[" << lo << ", " << hi << "]";
  const std::string in = range.str();
  return CLI::Validator(
      [lo, hi, in](std::string& text) -> std::string {
        char* end = nullptr;
        errno = 0;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v)) {
          return "expected a finite number, got '" + text + "'";
        }
        if (v < lo || v > hi) return "value " + text + " not in " + in;
        return {};
      },
      "FINITE in " + in);
}

CLI::Validator unsigned_decimal() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos) {
          return "expected an unsigned integer (digits only), got '" + text + "'";
        }
        errno = 0;
        (void)std::strtoull(text.c_str(), nullptr, 10);
        if (errno == ERANGE) return "value " + text + " exceeds 2^64 - 1";
        return {};
      },
      "UINT64");
}

}  // namespace calib::sim
