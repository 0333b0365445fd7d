#pragma once
// `calib-ground record`: registers the subcommand and its options on the
// ground tool's CLI11 app (ground/main.cpp).
#include <CLI/CLI.hpp>

#include "calib/ground/dds/recorder.hpp"

namespace calib::ground {

class RecordCommand {
 public:
  explicit RecordCommand(CLI::App& app);
  [[nodiscard]] bool parsed() const { return sub_ != nullptr && sub_->parsed(); }
  int run() const { return run_recorder(opt_); }

 private:
  CLI::App* sub_{nullptr};
  RecorderOptions opt_;
};

}  // namespace calib::ground
