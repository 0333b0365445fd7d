#include <gtest/gtest.h>

#include <cmath>

#include "calib/core/earth_orientation.hpp"
#include "calib/core/rotations.hpp"

using namespace calib;

TEST(EarthOrientation, IsARotationTurningAtTheEarthRate) {
  const EarthOrientationParams eop;
  for (double t : {0.0, 3600.0, 86400.0 * 3}) {
    const Mat3 C = itrs_from_gcrs(eop, t);
    EXPECT_LT((C * C.transpose() - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_NEAR(C.determinant(), 1.0, 1e-14);
    // A fixed inertial direction turns westward in J: C(t+dt) C(t)^T = Rot(-omega dt z_J).
    const double dt = 10.0;
    const Vec3 w = rot_log(itrs_from_gcrs(eop, t + dt) * C.transpose()) / dt;
    EXPECT_NEAR(w.norm(), kEarthRotationRate, 1e-9 * kEarthRotationRate * 1e3);
    EXPECT_LT((w.normalized() - Vec3(0, 0, -1)).norm(), 1e-6);
  }
}

TEST(EarthOrientation, PoleIsPrecessedFromGcrsZ) {
  // About 26.5 years after J2000 precession has moved the pole by ~0.3 deg (50"/yr * sin(23.4 deg)).
  const Mat3 C = itrs_from_gcrs(EarthOrientationParams{}, 0.0);
  const double angle = std::acos(C.row(2).dot(Vec3::UnitZ()));
  EXPECT_GT(angle, 0.1 * kRadPerDeg);
  EXPECT_LT(angle, 0.3 * kRadPerDeg);
}

TEST(EarthOrientation, Ut1OffsetRotatesAboutThePole) {
  EarthOrientationParams a, b;
  b.ut1_minus_utc_s = 0.5;
  const Vec3 d = rot_log(itrs_from_gcrs(b, 0.0) * itrs_from_gcrs(a, 0.0).transpose());
  EXPECT_NEAR(d.norm(), 0.5 * kEarthRotationRate, 1e-10);  // ERA advances at the sidereal rate per UT1 second
}
