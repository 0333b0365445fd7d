#pragma once
// `calib-ground monitor`: registers the subcommand and its options on the
// ground tool's CLI11 app (ground/main.cpp).
#include <CLI/CLI.hpp>

#include "calib/ground/dds/monitor.hpp"

namespace calib::ground {

class MonitorCommand {
 public:
  explicit MonitorCommand(CLI::App& app);
  [[nodiscard]] bool parsed() const { return sub_ != nullptr && sub_->parsed(); }
  int run();

 private:
  CLI::App* sub_{nullptr};
  MonitorOptions opt_;
  bool no_plot_{false};
};

}  // namespace calib::ground
