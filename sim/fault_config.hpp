#pragma once
// The [faults] section of a scenario (sim/README.md "Faults"): what
// sim/faults.hpp injects into a variant. Every fault off by default.

namespace calib::sim {

// Every key of [faults] (sim/README.md has meaning, unit, bound and default).
// A fraction of 0 turns its fault off.
struct FaultConfig {
  double centroid_outlier_fraction{0.0};  // of reported centroids
  double centroid_outlier_sigma{20.0};    // displacement, in sigma of a centroid's line of sight (centroid_sigma_rad)
  double misidentified_fraction{0.0};     // of catalogued markers' centroids: another marker's image under that id
  double tracker_dropout_fraction{0.0};   // of images: one tracker silent around the exposure
  double tracker_dropout_s{2.0};          // length of the silence, centred on the exposure
  double tracker_stuck_fraction{0.0};     // of images: one tracker repeats an old attitude
  double tracker_stuck_s{1.0};            // from exposure - this to exposure + this
  double gps_outage_fraction{0.0};        // of images: no GPS fix around the exposure
  double gps_outage_s{6.0};               // length of the outage, centred on the exposure
  double gps_jump_fraction{0.0};          // of fixes: one wild fix
  double gps_jump_m{1000.0};              // its position error, in a random direction
  double duplicate_fraction{0.0};         // of every input's samples: delivered twice
  double reorder_fraction{0.0};           // of every input's samples: delivered after the next later one of its stream
  double late_fraction{0.0};              // of every input's samples: delivered late_by_s late
  double late_by_s{1.0};
  double timestamp_jitter_s{0.0};         // sigma of a normal error added to every stamp (0 = off)
  double nan_fraction{0.0};               // of every input's samples: one value NaN
  double start_s{0.0};                    // sim-clock time: samples and exposures stamped earlier are not faulted

  [[nodiscard]] bool any() const;
  // Throws std::invalid_argument "faults.<key>: expected ..., got ..." for a value out of its bound.
  void validate() const;
};

}  // namespace calib::sim
