#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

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

TEST(EarthOrientation, TheTwoPartsComposeToTheFullModelBitForBit) {
  const EarthOrientationParams eop{2461213.0, 37.0, -0.1234, 1e-6, -2e-6};
  for (double t : {0.0, 1234.567, 86400.0 * 10.5}) {
    EXPECT_EQ(itrs_from_gcrs(eop, t, celestial_to_intermediate(eop, t)), itrs_from_gcrs(eop, t)) << t;
  }
}

TEST(EarthOrientation, HeldPrecessionNutationErrsBelowAMilliarcsecond) {
  // The onboard model (precession-nutation held on its 60 s grid) against
  // IAU 2006/2000A at every exposure time, over two days every 7 s: the angle
  // of C_JI(held) C_JI(full)^T. The bound is the documented one; the star
  // tracker's noise is 5 arcsec.
  const EarthOrientationParams eop{2461213.0, 37.0, 0.05, 1e-6, 2e-6};
  double worst = 0.0;
  for (double t = 0.0; t < 2 * 86400.0; t += 7.0) {
    const double t_q = precession_nutation_grid_time(t, kPrecessionNutationStepS);
    ASSERT_LE(t_q, t);
    ASSERT_GT(t_q, t - kPrecessionNutationStepS);
    const Mat3 held = itrs_from_gcrs(eop, t, celestial_to_intermediate(eop, t_q));
    worst = std::max(worst, rot_log(held * itrs_from_gcrs(eop, t).transpose()).norm());
  }
  EXPECT_LT(worst, 1e-3 * kRadPerArcsec);
  EXPECT_GT(worst, 0.0);  // the held model is an approximation: it does differ
  EXPECT_EQ(precession_nutation_grid_time(1234.5, 0.0), 1234.5);  // 0: the full model
  std::printf("held precession-nutation, worst error over two days: %.3g mas\n", worst / kRadPerArcsec * 1e3);
}
