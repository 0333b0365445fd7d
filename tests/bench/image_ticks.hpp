#pragma once
// The ticks of a SIL run that carry an image, for the DDS benchmarks
// (bench_dds_latency, bench_dds_breakdown): centroid -> estimate is timed on them.

#include <cstddef>
#include <type_traits>
#include <vector>

#include "calib/core/sensor_samples.hpp"
#include "calib/sim/dds/sil_run.hpp"
#include "calib/sim/playback.hpp"

namespace calib::bench {

// Ticks (0-based) whose samples include centroids of a known marker, i.e. that produce an estimate.
inline std::vector<bool> image_ticks(const sil::SilRun& run) {
  std::vector<bool> image(run.ticks.size(), false);
  sim::PlaybackCursor c;
  for (std::size_t k = 0; k < run.ticks.size(); ++k) {
    sim::deliver_until(run.v, run.ticks[k], c, [&]<class S>(const S&) {
      if (std::is_same_v<S, MarkerCentroid>) image[k] = true;
    });
  }
  return image;
}

// The first image tick at or after k, or image.size() if none.
inline std::size_t next_image_tick(const std::vector<bool>& image, std::size_t k) {
  while (k < image.size() && !image[k]) ++k;
  return k;
}

}  // namespace calib::bench
