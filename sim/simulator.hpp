#pragma once
// The simulator: builds the deterministic part of a scenario once (orbit,
// areas, pass timelines, spacecraft states at every sample time) and then
// generates Monte Carlo variants from it.
//
// Thread safety: after construction every member function is const and
// touches only immutable data and its own local Rngs, so run_variant and
// run_referencing_pass may be called from any number of threads at once.
//
// Randomness: variant k of a run seeded `seed` depends only on (seed, k), never
// on the order or thread in which variants are generated. Rng::for_variant(seed, k)
// is the variant's root; it hands out one seed per purpose (theta, f*,
// catalogue, pointing, star trackers, GPS, camera, referencing pass), and each
// purpose gets a stream per area (and per tracker). Consequences worth knowing:
// the same (seed, k) gives the same theta_true, f* and the same tracker-0
// noise for 1 and for 3 trackers; the referencing pass has the variant's
// theta_true and f* with independent pointing and sensor noise.
#include <cstdint>
#include <string>
#include <vector>

#include "calib/sim/config.hpp"
#include "calib/sim/orbit.hpp"
#include "calib/sim/pass.hpp"
#include "calib/sim/variant.hpp"

namespace calib::sim {

class Simulator {
 public:
  // Validates the configuration (std::invalid_argument), integrates the orbit
  // and builds every pass. Takes a few tenths of a second (Earth orientation
  // at every sample time).
  explicit Simulator(ScenarioConfig cfg);

  // Calibration data of every configured area.
  [[nodiscard]] VariantData run_variant(std::uint64_t seed, std::uint64_t k) const;
  [[nodiscard]] VariantData run_variant(std::uint64_t k) const { return run_variant(cfg_.seed, k); }

  // A second, independent pass over the referencing area (area B by default)
  // for geo-referencing: same theta_true and f* as run_variant(seed, k), fresh
  // pointing errors and sensor noise, no catalogue. It re-flies the area's
  // calibration pass (same orbit, same sample times): play it as its own session.
  [[nodiscard]] VariantData run_referencing_pass(std::uint64_t seed, std::uint64_t k) const;

  [[nodiscard]] const ScenarioConfig& config() const { return cfg_; }
  [[nodiscard]] const Orbit& orbit() const { return orbit_; }
  [[nodiscard]] const std::vector<PassGeometry>& passes() const { return passes_; }
  // Throws std::out_of_range for an unknown area name.
  [[nodiscard]] const PassGeometry& pass(const std::string& area_name) const;

 private:
  struct PassSeeds {
    std::uint64_t pointing, tracker, gps, camera;
  };
  VariantData start_variant(std::uint64_t seed, std::uint64_t k, bool referencing,
                            PassSeeds& calib_seeds, PassSeeds& ref_seeds,
                            std::uint64_t& catalogue_seed) const;
  void simulate_pass(const PassGeometry& pass, const PassSeeds& seeds, VariantData& out) const;
  static void sort_outputs(VariantData& out);

  ScenarioConfig cfg_;
  Orbit orbit_;
  std::vector<PassGeometry> passes_;
};

}  // namespace calib::sim
