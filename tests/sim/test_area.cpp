#include <gtest/gtest.h>

#include <cmath>

#include "calib/sim/area.hpp"
#include "calib/sim/earth.hpp"
#include "calib/sim/simulator.hpp"

using namespace calib;
using namespace calib::sim;

namespace {
const Simulator& scenario() {
  static const Simulator s{ScenarioConfig{}};
  return s;
}
const Marker& marker(const Area& a, int k) { return a.markers.at(static_cast<std::size_t>(k - 1)); }
}  // namespace

TEST(Area, GridNumberingIsFortranColumnMajor) {
  EXPECT_EQ(marker_number(4, 2, 3), 7);  // geo-referencing object No 7
  EXPECT_EQ(marker_number(4, 1, 1), 1);
  EXPECT_EQ(marker_number(4, 4, 4), 16);
  EXPECT_EQ(marker_number(4, 2, 1), 5);
  const char* names[3] = {"A", "B", "C"};
  for (int a = 1; a <= 3; ++a) {
    const Area& area = scenario().passes()[static_cast<std::size_t>(a - 1)].area;
    EXPECT_EQ(area.name, names[a - 1]);
    ASSERT_EQ(area.markers.size(), 16u);
    for (int k = 1; k <= 16; ++k) {
      const Marker& m = marker(area, k);
      EXPECT_EQ(m.k, k);
      EXPECT_EQ(m.id, static_cast<std::uint32_t>(100 * a + k));
      EXPECT_EQ(4 * (m.col - 1) + m.row, k);
    }
    EXPECT_EQ(marker(area, 7).col, 2);
    EXPECT_EQ(marker(area, 7).row, 3);
  }
}

TEST(Area, GridSpacingAndOrientation) {
  const double spacing = 5e3 / 3.0;
  for (const PassGeometry& p : scenario().passes()) {
    const Area& a = p.area;
    for (int col = 1; col <= 4; ++col) {
      for (int row = 1; row <= 4; ++row) {
        const Marker& m = marker(a, marker_number(4, col, row));
        EXPECT_NEAR(geodetic_from_ecef(m.r_J).h_m, 0.0, 1e-6);
        if (col < 4) {  // next column: along the flight direction
          const Vec3 d = marker(a, marker_number(4, col + 1, row)).r_J - m.r_J;
          EXPECT_NEAR(d.norm(), spacing, 0.01);
          EXPECT_GT(d.normalized().dot(a.along_J), std::cos(1e-3));
        }
        if (row < 4) {  // next row: to the right of the track
          const Vec3 d = marker(a, marker_number(4, col, row + 1)).r_J - m.r_J;
          EXPECT_NEAR(d.norm(), spacing, 0.01);
          EXPECT_GT(d.normalized().dot(a.right_J), std::cos(1e-3));
        }
      }
    }
    // The grid is centred on the area centre; the aim point is the 1-16 midpoint.
    EXPECT_LT((0.5 * (marker(a, 6).r_J + marker(a, 11).r_J) - a.centre_J).norm(), 1.0);
    EXPECT_LT((a.aim_J - 0.5 * (marker(a, 1).r_J + marker(a, 16).r_J)).norm(), 1e-9);
    EXPECT_NEAR(a.along_J.dot(a.right_J), 0.0, 1e-12);
  }
}

TEST(Area, CrossTrackOffsetsFromTheGroundTrack) {
  // Distance from the centre to the ground track: the least geodesic distance
  // to the sub-satellite point over the pass. Its sign: which side of the track.
  const EarthOrientationParams& eop = scenario().config().eop;
  const double expected[3] = {0.0, 100e3, 300e3};
  for (std::size_t i = 0; i < 3; ++i) {
    const Area& a = scenario().passes()[i].area;
    double best = 1e30, t_best = 0.0;
    for (double t = a.t_closest_s - 60.0; t <= a.t_closest_s + 60.0; t += 0.05) {
      const double d = ground_distance(earth_fixed_state(eop, scenario().orbit(), t).R_J, a.centre_J);
      if (d < best) best = d, t_best = t;
    }
    EXPECT_NEAR(best, expected[i], 1e3) << a.name;
    const EarthFixedState s = earth_fixed_state(eop, scenario().orbit(), t_best);
    if (expected[i] > 0.0) {
      EXPECT_GT((a.centre_J - s.R_J).dot(a.right_J), 0.0) << a.name;
    }
    // The slant-range closest approach is within seconds of the ground-track one.
    EXPECT_NEAR(t_best, a.t_closest_s, 1.0) << a.name;
  }
}

TEST(Area, ClosestApproachIsZeroDoppler) {
  for (const PassGeometry& p : scenario().passes()) {
    const EarthFixedState s = earth_fixed_state(scenario().config().eop, scenario().orbit(), p.area.t_closest_s);
    EXPECT_NEAR((s.R_J - p.area.centre_J).normalized().dot(s.V_J.normalized()), 0.0, 1e-9);
  }
}
