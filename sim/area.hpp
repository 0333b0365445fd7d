#pragma once
// A ground area and its markers. The area centre is placed `cross_track_m`
// from the ground track (geodesic, perpendicular to the track at the nominal
// pass time), then the pass's exact closest approach is found and the marker
// grid is laid out in the local tangent plane at the centre, aligned with the
// ground-track direction at closest approach, and dropped onto the WGS-84
// ellipsoid along the normal (h = 0).
//
// Grid numbering (method.md section 7): Fortran column-major,
//   k = n (col - 1) + row,  col = 1..n along the flight direction,
//   row = 1..n across it, increasing to the right of the ground track.
// Marker id = 100 * area_index + k (area_index is 1-based).
#include <cstdint>
#include <string>
#include <vector>

#include "calib/core/earth_orientation.hpp"
#include "calib/core/types.hpp"
#include "calib/sim/config.hpp"
#include "calib/sim/orbit.hpp"

namespace calib::sim {

struct Marker {
  std::uint32_t id{0};
  int k{0};     // local number 1..n^2
  int col{0};
  int row{0};
  Vec3 r_J{Vec3::Zero()};
  double lat_deg{0.0};
  double lon_deg{0.0};
};

struct Area {
  std::string name;
  int index{0};                // 1-based, order of the scenario's [[area]] list
  double t_closest_s{0.0};     // exact closest approach of the spacecraft to the centre
  Vec3 centre_J{Vec3::Zero()}; // on the ellipsoid
  Vec3 along_J{Vec3::Zero()};  // unit, tangent plane at the centre, flight direction
  Vec3 right_J{Vec3::Zero()};  // unit, tangent plane, right of the flight direction
  Vec3 aim_J{Vec3::Zero()};    // midpoint of markers 1 and n^2 (the nominal aim point)
  std::vector<Marker> markers; // sorted by k
};

// Nominal closest-approach time of an area: its pass_time_s if given, else
// revolution * period + (arg_latitude - orbit arg_latitude) / mean motion.
double nominal_pass_time(const AreaConfig& area, const OrbitConfig& orbit_cfg);

// Time near t_guess where the slant range from the spacecraft to p_J is least,
// i.e. (R_J - p_J) . V_J = 0 (Newton on the dense orbit, to 1 us).
double closest_approach_time(const EarthOrientationParams& eop, const Orbit& orbit, const Vec3& p_J,
                             double t_guess);

Area place_area(const AreaConfig& cfg, int index, const MarkerConfig& markers,
                const OrbitConfig& orbit_cfg, const Orbit& orbit, const EarthOrientationParams& eop);

// Local number k of (col, row) on an n x n grid, and back.
inline int marker_number(int n, int col, int row) { return n * (col - 1) + row; }

}  // namespace calib::sim
