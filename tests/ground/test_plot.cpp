// Plots start gnuplot without a shell, and hostile paths and titles stay data.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <stdexcept>

#include "calib/ground/plot.hpp"

using namespace calib;
using namespace calib::ground;

namespace {

std::vector<ConvergencePoint> some_points() {
  std::vector<ConvergencePoint> pts;
  for (int k = 1; k <= 8; ++k) {
    ConvergencePoint p;
    p.t_s = k;
    p.markers = k;
    p.error_arcsec = Vec3(1.0 / k, -1.0 / k, 2.0 / k);
    p.sigma_arcsec = Vec3(2.0 / k, 2.0 / k, 4.0 / k);
    pts.push_back(p);
  }
  return pts;
}

}  // namespace

TEST(Plot, HostilePathAndTitleRunNothing) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "calib_plot_test" / "x'; touch PWNED_SHELL; echo '";
  fs::remove_all(dir.parent_path());
  fs::remove("PWNED_SHELL");  // left in the working directory by a run of a shell-plot mutant
  fs::create_directories(dir);
  const fs::path pwned = dir / "PWNED_GNUPLOT";
  const std::string title = "t'\nsystem \"touch '" + pwned.string() + "'\"\nset title '";
  const std::string out = (dir / "conv").string();
  write_convergence_plot(some_points(), title, out + ".csv", out + ".png", "");
  EXPECT_TRUE(fs::exists(out + ".png"));
  EXPECT_FALSE(fs::exists(pwned));
  EXPECT_FALSE(fs::exists("PWNED_SHELL"));
  EXPECT_FALSE(fs::exists(dir / "PWNED_SHELL"));
  fs::remove_all(dir.parent_path());
  fs::remove("PWNED_SHELL");
}

TEST(Plot, AFailedPlotIsAnError) {
  namespace fs = std::filesystem;
  const fs::path missing = fs::temp_directory_path() / "calib_plot_no_such_dir" / "sub" / "conv";
  fs::remove_all(missing.parent_path().parent_path());
  EXPECT_THROW(write_convergence_plot(some_points(), "t", missing.string() + ".csv", missing.string() + ".png", ""),
               std::runtime_error);
}

// The provenance comments come first, and gnuplot still plots the data after them.
TEST(Plot, CommentLinesBeforeTheHeaderAreWrittenAndSkipped) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "calib_plot_comments";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string out = (dir / "conv").string();
  write_convergence_plot(some_points(), "t", out + ".csv", out + ".png", "# version: x\n# wall_s: 1.000\n");
  std::ifstream f(out + ".csv");
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line, "# version: x");
  std::getline(f, line);
  EXPECT_EQ(line, "# wall_s: 1.000");
  std::getline(f, line);
  EXPECT_EQ(line.rfind("t_s,markers,", 0), 0u) << line;
  int rows = 0;
  while (std::getline(f, line)) ++rows;
  EXPECT_EQ(rows, 8);
  EXPECT_GT(fs::file_size(out + ".png"), 1000u);
  fs::remove_all(dir);
}
