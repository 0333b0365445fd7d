#pragma once
// Data sets: the calibration's inputs as files, in the format of
// docs/data-format.md (version kDataFormatVersion), so that data this project
// did not make - another simulator, a rig, flight telemetry - can be solved,
// replayed into the flight task and played over DDS, and a simulated variant
// or a recorded rig run can be written for others.
//
// One folder per data set: manifest.toml (format version, epoch, Earth
// orientation, camera model, C*_EK, trackers, the sensor specification, the
// onboard settings unless the flight defaults, the marker ids, the files) and one CSV per input: star_tracker.csv, gps.csv,
// centroids.csv, optionally catalogue.csv (known markers) and truth.toml
// (simulated sets). A data set read is a VariantData - what the simulator
// makes - so every consumer (ground::assemble, ground::replay_task,
// sim::deliver_until) takes it unchanged.
//
// Readers refuse a bad file with DataSetError "file:line:column: what"; no row
// is dropped or repaired. Writers give each double its shortest exact text
// (std::to_chars), which strtod reads back to the same double: write then
// read is the identity, bit for bit.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "calib/sim/config.hpp"
#include "calib/sim/variant.hpp"
#include "calib/task/onboard_settings.hpp"
#include "calib/task/onboard_tuning.hpp"

namespace calib::sim {

// The newest version this program reads and writes. Version 2 adds the
// optional [onboard] table; a set without one is written as version 1, as
// before, and every version up to this one is read.
inline constexpr int kDataFormatVersion = 2;

class DataSetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// How many rows of each kind a data set holds.
struct DataSetCounts {
  std::size_t star_tracker{0};
  std::size_t gps{0};
  std::size_t centroids{0};
  std::size_t catalogue{0};
  std::size_t images{0};
  std::size_t markers{0};  // ids declared in the manifest
  bool truth{false};
};

// The true misalignment at one image's exposure (truth_theta.csv): a set
// simulated with a moving theta carries one row per image.
struct ExposureTheta {
  double t_s{0.0};
  std::uint32_t image_id{0};
  Vec3 theta{Vec3::Zero()};  // rad: C_EK(t) = rot_exp(theta) C*_EK
};

struct DataSet {
  std::string name;
  std::string description;
  // Sensor streams in file order, the a-priori values (camera model f*,
  // C*_EK, Earth orientation, tracker count, calibration markers) and, when
  // has_truth, truth.theta, truth.C_EK, truth.focal_length_m.
  VariantData v;
  SensorNoise noise;                      // the sensor specification (1 sigma)
  std::vector<std::uint32_t> marker_ids;  // every marker a centroid may name
  bool has_truth{false};
  // How the onboard filter and the task's checks ran beyond what `noise`
  // gives (gates, moving-theta tuning, recovery): the manifest's [onboard]
  // table, the flight defaults without one. A replay runs them as they are.
  OnboardSettings onboard{};
  // With has_truth, a moving truth: theta at each image's exposure, in time
  // order (truth_theta.csv, format version 2). Empty: theta is
  // truth.theta throughout.
  std::vector<ExposureTheta> truth_theta;
};

// The format version `d` is written in: the lowest that holds it.
int format_version_for(const DataSet& d);

// Reads the folder `dir`. Throws DataSetError.
DataSet read_dataset(const std::string& dir);

// Writes `d` into `dir` (created if missing; existing files of the format
// overwritten) in metres, ITRS and scalar-first quaternions. Throws
// DataSetError if a value cannot be written so that it reads back the same
// (e.g. an epoch that ISO-8601 with nanoseconds does not represent exactly).
void write_dataset(const std::string& dir, const DataSet& d);

// A simulated variant as a data set, truth included (theta at every exposure
// if it moves); the marker ids are the variant's markers (truth.markers) and
// whatever its centroids and catalogue name.
// A moving truth as a data set carries it: theta at each exposure of a
// variant whose misalignment moves (truth.moving), empty otherwise.
std::vector<ExposureTheta> moving_truth(const VariantData& v);

DataSet dataset_from_variant(const VariantData& v, const SensorNoise& noise, std::string name,
                             std::string description);

// Variant k of a scenario run seeded `seed` (cfg.seed and the tracker count
// as given), as the Monte Carlo makes it (Simulator::run_variant, the
// scenario's sensor specification sensor_noise()), as a data set named after
// the scenario, seed, variant and tracker count.
DataSet simulate_dataset(ScenarioConfig cfg, std::uint64_t seed, std::uint64_t k);

DataSetCounts counts(const DataSet& d);

// "N star-tracker rows (T trackers), N GPS fixes, N centroids in N images, N
// catalogue entries, N marker ids, truth: yes/no[ (moving: theta at N
// exposures)][, onboard settings: the set's [onboard]]".
std::string summary(const DataSet& d);

// ISO-8601 UTC ("2026-06-21T12:00:00" with an optional fraction and "Z") <->
// Julian date (UTC), through ERFA (eraDtf2d, eraD2dtf). Throws DataSetError.
double jd_utc_from_iso(const std::string& iso);
std::string iso_from_jd_utc(double jd_utc);
// TAI-UTC at a UTC Julian date from ERFA's table of leap seconds (eraDat).
double tai_minus_utc_at(double jd_utc);

}  // namespace calib::sim
