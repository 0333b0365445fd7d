#pragma once
// Scenario files (TOML). Every key carries its unit in its name and every key
// is required, except area.pass_time_s; an unknown key is an error (a typo
// must not silently fall back to a default). sim/README.md lists the keys;
// sim/scenarios/*.toml are complete examples.
//
// Errors are ScenarioError with a message "file:line: key: expected ..., got ...".
#include <stdexcept>
#include <string>
#include <string_view>

#include "calib/sim/config.hpp"

namespace calib::sim {

class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Also records the file and the SHA-256 of its bytes in `source`.
ScenarioConfig load_scenario(const std::string& path);

// Same from TOML text; `source_name` stands for the file name in messages.
ScenarioConfig parse_scenario(std::string_view toml_text, const std::string& source_name);

}  // namespace calib::sim
