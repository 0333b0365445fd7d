#include "calib/sim/area.hpp"

#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/Geodesic.hpp>
#include <GeographicLib/LocalCartesian.hpp>
#include <cmath>
#include <stdexcept>

#include "calib/sim/earth.hpp"

namespace calib::sim {

double nominal_pass_time(const AreaConfig& area, const OrbitConfig& orbit_cfg) {
  if (area.pass_time_s) return *area.pass_time_s;
  double du = std::fmod(area.arg_latitude_rad - orbit_cfg.arg_latitude_rad, 2.0 * kPi);
  if (du < 0.0) du += 2.0 * kPi;
  return (static_cast<double>(area.revolution) + du / (2.0 * kPi)) * circular_period_s(orbit_cfg);
}

double closest_approach_time(const EarthOrientationParams& eop, const Orbit& orbit, const Vec3& p_J,
                             double t_guess) {
  double t = t_guess;
  for (int it = 0; it < 20; ++it) {
    const EarthFixedState s = earth_fixed_state(eop, orbit, t);
    const Vec3 d = s.R_J - p_J;
    // d/dt of d.V is |V|^2 + d.A; d.A ~ -mu/r^2 * (radial part of d) matters
    // for off-track points, so estimate the derivative by a finite difference.
    const double f = d.dot(s.V_J);
    const EarthFixedState s2 = earth_fixed_state(eop, orbit, t + 1.0);
    const double df = (s2.R_J - p_J).dot(s2.V_J) - f;
    const double dt = -f / df;
    t += dt;
    if (std::abs(dt) < 1e-6) return t;
  }
  throw std::runtime_error("closest_approach_time: Newton did not converge");
}

Area place_area(const AreaConfig& cfg, int index, const MarkerConfig& mcfg,
                const OrbitConfig& orbit_cfg, const Orbit& orbit, const EarthOrientationParams& eop) {
  const auto& geod = GeographicLib::Geodesic::WGS84();
  Area area;
  area.name = cfg.name;
  area.index = index;

  // Centre: perpendicular to the ground track at the nominal pass time.
  const double t_nom = nominal_pass_time(cfg, orbit_cfg);
  const EarthFixedState s = earth_fixed_state(eop, orbit, t_nom);
  const Geodetic nadir = geodetic_from_ecef(s.R_J);
  const Mat3 enu = enu_axes(nadir.lat_deg, nadir.lon_deg);
  const Vec3 v_enu = enu.transpose() * s.V_J;
  const double track_azimuth_deg = std::atan2(v_enu.x(), v_enu.y()) / kRadPerDeg;
  Geodetic c;
  geod.Direct(nadir.lat_deg, nadir.lon_deg, track_azimuth_deg + 90.0, cfg.cross_track_m, c.lat_deg,
              c.lon_deg);
  area.centre_J = ecef_from_geodetic(c);

  area.t_closest_s = closest_approach_time(eop, orbit, area.centre_J, t_nom);
  const EarthFixedState ca = earth_fixed_state(eop, orbit, area.t_closest_s);
  const Mat3 enu_c = enu_axes(c.lat_deg, c.lon_deg);
  const Vec3 up = enu_c.col(2);
  area.along_J = (ca.V_J - ca.V_J.dot(up) * up).normalized();
  area.right_J = area.along_J.cross(up);

  // Grid in the tangent plane (LocalCartesian works in ENU), then onto h = 0.
  const GeographicLib::LocalCartesian local(c.lat_deg, c.lon_deg, 0.0,
                                            GeographicLib::Geocentric::WGS84());
  const Vec3 along_enu = enu_c.transpose() * area.along_J;
  const Vec3 right_enu = enu_c.transpose() * area.right_J;
  const int n = mcfg.grid_size;
  const double spacing = mcfg.grid_side_m / static_cast<double>(n - 1);
  const double mid = 0.5 * static_cast<double>(n + 1);
  for (int col = 1; col <= n; ++col) {
    for (int row = 1; row <= n; ++row) {
      const Vec3 p = (col - mid) * spacing * along_enu + (row - mid) * spacing * right_enu;
      Marker m;
      m.col = col;
      m.row = row;
      m.k = marker_number(n, col, row);
      m.id = static_cast<std::uint32_t>(100 * index + m.k);
      double h = 0.0;
      local.Reverse(p.x(), p.y(), p.z(), m.lat_deg, m.lon_deg, h);
      m.r_J = ecef_from_geodetic({m.lat_deg, m.lon_deg, 0.0});
      area.markers.push_back(m);
    }
  }
  area.aim_J = 0.5 * (area.markers.front().r_J + area.markers.back().r_J);
  return area;
}

}  // namespace calib::sim
