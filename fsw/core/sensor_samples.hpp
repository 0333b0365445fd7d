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
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.t_s, s.q_IE, s.tracker_id);
  }
};

// Earth-fixed (ITRS, frame J) position and velocity of the spacecraft.
struct GpsFix {
  double t_s{0.0};
  Vec3 R_J{Vec3::Zero()};
  Vec3 V_J{Vec3::Zero()};
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.t_s, s.R_J, s.V_J);
  }
};

// One marker's image centroid on the focal plane of one exposure.
struct MarkerCentroid {
  std::uint32_t image_id{0};
  std::uint32_t marker_id{0};
  double t_exposure_s{0.0};
  double x_m{0.0};
  double y_m{0.0};
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.image_id, s.marker_id, s.t_exposure_s, s.x_m, s.y_m);
  }
};

// Catalogue position of a known marker (ground control point), frame J.
struct CatalogueEntry {
  std::uint32_t marker_id{0};
  Vec3 r_J{Vec3::Zero()};
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.marker_id, s.r_J);
  }
};

}  // namespace calib
