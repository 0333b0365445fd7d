#pragma once
// Fault campaigns: what a scenario's optional [faults] section injects into a
// variant's sensor outputs after they are generated (sim/README.md "Faults").
//
// Absent section = every fault off, and then nothing changes: apply_faults()
// returns without touching the variant or drawing a random number. The faults
// draw from their own stream, the ninth output of the variant's root
// (Rng::for_variant(seed, k), simulator.cpp), one sub-stream per kind, so
// turning a fault on shifts no other random draw, and one kind does not shift
// another's.
//
// Delivery faults (duplicated, reordered, late samples) are written as the
// order of the variant's vectors: each input is a first-in first-out link, a
// sample leaves it at the first tick at or after its stamp and never before the
// samples queued ahead of it (sim/playback.hpp). The in-process replay and
// calib-sim play the same vectors through deliver_until(), so they play the
// same faulted stream.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "calib/sim/fault_config.hpp"
#include "calib/sim/variant.hpp"

namespace calib::sim {

struct ScenarioConfig;

enum class FaultKind : std::uint8_t {
  kCentroidOutlier,
  kMisidentified,
  kTrackerDropout,
  kTrackerStuck,
  kGpsOutage,
  kGpsJump,
  kDuplicate,
  kReorder,
  kLate,
  kJitter,
  kNan,
  kCount
};
inline constexpr int kFaultKindCount = static_cast<int>(FaultKind::kCount);
const char* to_string(FaultKind k);

// One sample as generated: input (kInputIndex: 0 star tracker, 1 GPS, 2
// centroid), stamp, and for a tracker its id, for a centroid its image and marker.
struct SampleId {
  int input{0};
  double t_s{0.0};
  std::uint32_t image_id{0};
  std::uint32_t id{0};  // tracker id, or marker id
  friend bool operator==(const SampleId&, const SampleId&) = default;
};

// One injection. `value`: outlier displacement (m on the focal plane), the
// marker whose image is reported instead (misidentified), the image id whose exposure an event
// is centred on (dropout, stuck, outage), the jump (m), the stamp offset
// (jitter, late: s); 0 otherwise.
struct FaultRecord {
  FaultKind kind{FaultKind::kCount};
  SampleId sample{};
  double value{0.0};
};

struct FaultLog {
  std::vector<FaultRecord> records;  // in the order injected
  // Image-level events (dropout, stuck, outage): one per image hit.
  std::array<std::size_t, kFaultKindCount> events{};

  [[nodiscard]] std::size_t count(FaultKind k) const;
  [[nodiscard]] std::size_t count(FaultKind k, int input) const;
};

// The per-axis line-of-sight sigma of one centroid at nadir as the sensor
// specification gives it (sim/sensor_noise.hpp): tracker about E axes 1 and 2,
// reading error over f, GPS and catalogue over the altitude. The unit of
// centroid_outlier_sigma.
double centroid_sigma_rad(const ScenarioConfig& cfg);

// Applies cfg.faults to v's sensor outputs (v from Simulator::run_variant of cfg).
FaultLog apply_faults(const ScenarioConfig& cfg, VariantData& v);

}  // namespace calib::sim
