#pragma once
// The calibration task's inputs as plain values, one struct per sensor. The DDS
// topics (idl/) carry exactly these fields; the simulator produces them in-process.
// Times are sim-clock seconds since the scenario epoch (core/earth_orientation.hpp).
#include <cstdint>

#include "calib/core/types.hpp"

namespace calib {

// Inertial attitude of the star tracker frame E: q_IE (v_I = q_IE v_E).
struct StarTrackerSample {
  double t_s{0.0};
  Quat q_IE{Quat::Identity()};
  std::uint8_t tracker_id{0};
};

// Earth-fixed (ITRS, frame J) position and velocity of the spacecraft.
struct GpsFix {
  double t_s{0.0};
  Vec3 R_J{Vec3::Zero()};
  Vec3 V_J{Vec3::Zero()};
};

// One marker's image centroid on the focal plane of one exposure.
struct MarkerCentroid {
  std::uint32_t image_id{0};
  std::uint32_t marker_id{0};
  double t_exposure_s{0.0};
  double x_m{0.0};
  double y_m{0.0};
};

// Catalogue position of a known marker (ground control point), frame J.
struct CatalogueEntry {
  std::uint32_t marker_id{0};
  Vec3 r_J{Vec3::Zero()};
};

}  // namespace calib
