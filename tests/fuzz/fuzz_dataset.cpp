// Fuzzes the data-set reader (sim/dataset.hpp, docs/data-format.md), the trust
// boundary of real data: the input's first byte picks one file of a small
// data set (manifest.toml, the four CSVs, truth.toml), the rest of the input
// is that file's text, the other files are the example's first rows (its
// manifest made version 2 with a truth_theta.csv of its first images; that
// file is left out when a fuzzed manifest does not name it, since an unnamed
// CSV in the folder is refused). Every
// input either reads, and then writes and reads back to the same counts and
// format version, or is refused with a DataSetError that names a file of the
// folder. Any other exception escapes and is a finding (libFuzzer reports it;
// the corpus replay aborts).
#include <unistd.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include "calib/sim/dataset.hpp"

namespace fs = std::filesystem;

namespace {

constexpr std::array<const char*, 7> kFiles{"manifest.toml", "star_tracker.csv", "gps.csv",   "centroids.csv",
                                           "catalogue.csv", "truth.toml",       "truth_theta.csv"};
constexpr std::size_t kManifest = 0;
constexpr std::size_t kTruthTheta = 6;
constexpr int kRowsKept = 40;  // of each CSV: a small set reads in microseconds

// The example's files, each CSV cut to its first kRowsKept lines after the header.
std::array<std::string, kFiles.size()> base_files() {
  std::array<std::string, kFiles.size()> out;
  out[kTruthTheta] =
      "t_s,image_id,theta_x_rad,theta_y_rad,theta_z_rad\n"
      "2243,101,2.2e-3,5.6e-3,2.1e-3\n2250,102,2.2e-3,5.6e-3,2.2e-3\n";
  for (std::size_t i = 0; i < kTruthTheta; ++i) {
    std::ifstream in(fs::path(CALIB_FUZZ_DATASET) / kFiles[i]);
    std::ostringstream text;
    int data_lines = 0;
    for (std::string line; std::getline(in, line);) {
      const bool csv = fs::path(kFiles[i]).extension() == ".csv";
      if (csv && !line.empty() && line[0] != '#' && ++data_lines > kRowsKept + 1) break;  // + the header
      text << line << '\n';
    }
    out[i] = text.str();
  }
  // The base manifest names the moving truth (format version 2), so that a fuzzed truth_theta.csv is read.
  std::string& m = out[kManifest];
  const auto replace = [&m](const std::string& from, const std::string& to) {
    m.replace(m.find(from), from.size(), to);
  };
  replace("format_version = 1", "format_version = 2");
  replace("truth = \"truth.toml\"\n", "truth = \"truth.toml\"\ntruth_theta = \"truth_theta.csv\"\n");
  return out;
}

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << text;
}

// The folder the inputs are written to, removed when the process ends.
struct ScratchFolder {
  fs::path root = fs::temp_directory_path() / ("calib_fuzz_dataset_" + std::to_string(getpid()));
  ScratchFolder() { fs::create_directories(root / "set"); }
  ~ScratchFolder() {
    std::error_code ec;
    fs::remove_all(root, ec);
  }
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;
};

void check_refusal(const calib::sim::DataSetError& e, const fs::path& dir) {
  if (std::string(e.what()).rfind(dir.string() + "/", 0) != 0) __builtin_trap();  // the message names a file
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::array<std::string, kFiles.size()> base = base_files();
  static const ScratchFolder scratch;
  const fs::path dir = scratch.root / "set";
  const fs::path copy = scratch.root / "copy";
  const std::size_t pick = size > 0 ? data[0] % kFiles.size() : 0;
  std::array<std::string, kFiles.size()> text = base;
  if (size > 0) text[pick] = std::string(reinterpret_cast<const char*>(data) + 1, size - 1);
  for (std::size_t i = 0; i < kFiles.size(); ++i) {
    if (i == kTruthTheta && text[kManifest].find("truth_theta") == std::string::npos) {
      fs::remove(dir / kFiles[i]);
      continue;
    }
    write_file(dir / kFiles[i], text[i]);
  }
  calib::sim::DataSet d;
  try {
    d = calib::sim::read_dataset(dir.string());
  } catch (const calib::sim::DataSetError& e) {
    check_refusal(e, dir);
    return 0;
  }
  // What was read writes and reads back: the same rows, the same version.
  try {
    calib::sim::write_dataset(copy.string(), d);
  } catch (const calib::sim::DataSetError&) {
    return 0;  // a value without an exact text form (an epoch) is refused by the writer, not written wrong
  }
  const calib::sim::DataSet back = calib::sim::read_dataset(copy.string());  // a refusal here escapes: a finding
  if (calib::sim::summary(back) != calib::sim::summary(d) ||
      calib::sim::format_version_for(back) != calib::sim::format_version_for(d)) {
    __builtin_trap();
  }
  return 0;
}
