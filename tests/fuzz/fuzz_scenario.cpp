// Fuzzes the scenario loader (sim/scenario.hpp) with arbitrary text: every
// input either loads, and then passes ScenarioConfig::validate, or is refused
// with a ScenarioError naming the file. Any other exception escapes and is a
// finding (libFuzzer reports it; the corpus replay aborts).
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "calib/sim/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const calib::sim::ScenarioConfig c = calib::sim::parse_scenario(text, "fuzz.toml");
    c.validate();  // throws std::invalid_argument if the loader let a bad value through: a finding
  } catch (const calib::sim::ScenarioError& e) {
    if (std::string(e.what()).rfind("fuzz.toml", 0) != 0) __builtin_trap();  // the message names the file
  }
  return 0;
}
