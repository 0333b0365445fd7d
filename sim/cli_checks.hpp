#pragma once
// Checks of command-line values shared by calib-sim and calib-ground.
// CLI11's own Range lets NaN through (every comparison with NaN is false), so
// a time bound of "nan" would never end; and it parses "-1" into an unsigned
// option as 2^64 - 1. These refuse both, with the reason.
#include <CLI/CLI.hpp>

namespace calib::sim {

// A finite number in [lo, hi] (NaN and infinities refused).
CLI::Validator finite_in(double lo, double hi);

// An unsigned decimal integer (digits only, no sign), any value of std::uint64_t.
CLI::Validator unsigned_decimal();

}  // namespace calib::sim
