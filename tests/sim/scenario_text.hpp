#pragma once
// Scenario text helpers shared by the sim tests that edit a checked-in
// scenario and check the loader's message.
#include <fstream>
#include <sstream>
#include <string>

#include "calib/sim/scenario.hpp"

namespace calib::sim::test {

inline const std::string kScenarioDir = CALIB_SIM_SCENARIO_DIR;

inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The loader's message for `text`, or "(no error)".
inline std::string error_of(const std::string& text) {
  try {
    parse_scenario(text, "bad.toml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "(no error)";
}

inline bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace calib::sim::test
