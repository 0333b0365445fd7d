// Earth orientation against independent references.
//
// The simulator and the flight code call the same itrs_from_gcrs(), so a wrong
// time scale or a swapped argument cancels in every end-to-end comparison; only
// an outside reference catches it. Two references are used:
//
//  1. The published test values of the ERFA library (the validation program
//     t_erfa_c.c of liberfa/erfa, values inherited from SOFA's t_sofa_c.c):
//     eraC2t06a, eraC2i06a, eraEra00, eraSp00, eraPom00 at their documented
//     inputs, to the tolerances printed there. This checks the ERFA we link.
//  2. Our itrs_from_gcrs() against (a) the published eraC2t06a example itself,
//     with the EOP chosen so that our time arithmetic hands ERFA exactly the
//     published (TT, UT1) dates, and (b) the CIO-based chain
//     C_JI = W(xp, yp, s') R3(ERA(UT1)) C2I(TT) built here from the component
//     calls, with TT and UT1 obtained from UTC by ERFA's own time-scale
//     functions (eraUtctai + eraTaitt, eraUtcut1), at the IERS EOP of the
//     "SOFA Tools for Earth Attitude" worked example (2007-04-05 12:00 UTC:
//     UT1-UTC = -0.072073685 s, xp = 0.0349282", yp = 0.4833163", TAI-UTC = 33 s).
//     This catches UT1 computed from TT (69 s of Earth rotation, 5e-3 rad),
//     TT = TAI, swapped xp/yp and a transposed matrix.
#include <gtest/gtest.h>

#include <erfa.h>

#include <cmath>

#include "calib/core/earth_orientation.hpp"
#include "calib/core/rotations.hpp"

using namespace calib;

namespace {

Mat3 from_erfa(double r[3][3]) {
  Mat3 C;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) C(i, j) = r[i][j];
  return C;
}

// ERFA t_erfa_c.c, t_c2t06a: tta = uta = 2400000.5, ttb = utb = 53736.0 (2006-01-01 TT),
// xp = 2.55060238e-7, yp = 1.860359247e-6 rad.
constexpr double kC2t06aXp = 2.55060238e-7;
constexpr double kC2t06aYp = 1.860359247e-6;
const double kC2t06a[3][3] = {
    {-0.1810332128305897282, 0.9834769806938592296, 0.6555550962998436505e-4},
    {-0.9834768134136214897, -0.1810332203649130832, 0.5749800844905594110e-3},
    {0.5773474024748545878e-3, 0.3961816829632690581e-4, 0.9999998325501747785}};

// "SOFA Tools for Earth Attitude", the worked example's IERS values (2007-04-05 12:00 UTC).
constexpr double kCookbookUtcJd = 2454196.0;
constexpr double kCookbookTaiMinusUtc = 33.0;
constexpr double kCookbookDut1 = -0.072073685;
constexpr double kCookbookXp = 0.0349282 * kRadPerArcsec;
constexpr double kCookbookYp = 0.4833163 * kRadPerArcsec;

// C_JI from ERFA's components, with TT and UT1 from ERFA's time-scale functions.
Mat3 reference_c2t(double utc1, double utc2, double dut1, double xp, double yp) {
  double tai1, tai2, tt1, tt2, ut11, ut12;
  EXPECT_EQ(eraUtctai(utc1, utc2, &tai1, &tai2), 0);
  EXPECT_EQ(eraTaitt(tai1, tai2, &tt1, &tt2), 0);
  EXPECT_EQ(eraUtcut1(utc1, utc2, dut1, &ut11, &ut12), 0);
  double rc2i[3][3], rpom[3][3], rc2t[3][3];
  eraC2i06a(tt1, tt2, rc2i);
  const double era = eraEra00(ut11, ut12);
  const double sp = eraSp00(tt1, tt2);
  eraPom00(xp, yp, sp, rpom);
  eraC2tcio(rc2i, era, rpom, rc2t);
  return from_erfa(rc2t);
}

}  // namespace

TEST(EarthOrientationReference, ErfaReproducesItsPublishedTestValues) {
  double r[3][3];
  eraC2t06a(2400000.5, 53736.0, 2400000.5, 53736.0, kC2t06aXp, kC2t06aYp, r);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(r[i][j], kC2t06a[i][j], 1e-12) << "eraC2t06a " << i << j;

  // t_c2i06a
  const double c2i[3][3] = {{0.9999998323037159379, 0.5581121329587613787e-9, -0.5791308487740529749e-3},
                            {-0.2384253169452306581e-7, 0.9999999991917467827, -0.4020579392895682558e-4},
                            {0.5791308482835292617e-3, 0.4020580099454020310e-4, 0.9999998314954628695}};
  eraC2i06a(2400000.5, 53736.0, r);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(r[i][j], c2i[i][j], 1e-12) << "eraC2i06a " << i << j;

  // t_era00, t_sp00
  EXPECT_NEAR(eraEra00(2400000.5, 54388.0), 0.4022837240028158102, 1e-12);
  EXPECT_NEAR(eraSp00(2400000.5, 52541.0), -0.6216698469981019309e-11, 1e-12);

  // t_pom00: the off-diagonal terms to 1e-16 as published.
  const double pom[3][3] = {{0.9999999999999674721, -0.1367174580728846989e-10, 0.2550602379999972345e-6},
                            {0.1414624947957029801e-10, 0.9999999999982695317, -0.1860359246998866389e-5},
                            {-0.2550602379741215021e-6, 0.1860359247002414021e-5, 0.9999999999982370039}};
  eraPom00(kC2t06aXp, kC2t06aYp, -0.1367174580728891460e-10, r);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(r[i][j], pom[i][j], i == j ? 1e-12 : 1e-16) << "eraPom00 " << i << j;
}

TEST(EarthOrientationReference, OurMatrixIsThePublishedC2t06aExample) {
  // The example has TT = UT1 = MJD 53736.0. With the sim clock's epoch at MJD 0
  // (JD 2400000.5), t = 53736 days, TAI - UTC = -32.184 s and UT1 - UTC = 0, our
  // arithmetic gives ERFA exactly those two-part dates: the published matrix must
  // come out to the published tolerance.
  EarthOrientationParams eop;
  eop.epoch_jd_utc = 2400000.5;
  eop.tai_minus_utc_s = -32.184;
  eop.ut1_minus_utc_s = 0.0;
  eop.xp_rad = kC2t06aXp;
  eop.yp_rad = kC2t06aYp;
  const Mat3 C = itrs_from_gcrs(eop, 53736.0 * 86400.0);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(C(i, j), kC2t06a[i][j], 1e-12) << i << j;
  // xp and yp are 1.6e-6 rad apart: swapping them moves elements by that much.
  std::swap(eop.xp_rad, eop.yp_rad);
  EXPECT_GT((itrs_from_gcrs(eop, 53736.0 * 86400.0) - Mat3(C)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(EarthOrientationReference, TimeScalesAndPolarMotionFollowTheIersDefinitions) {
  // The cookbook's EOP; sim times across a day so that the UTC fraction varies.
  EarthOrientationParams eop;
  eop.epoch_jd_utc = kCookbookUtcJd;
  eop.tai_minus_utc_s = kCookbookTaiMinusUtc;
  eop.ut1_minus_utc_s = kCookbookDut1;
  eop.xp_rad = kCookbookXp;
  eop.yp_rad = kCookbookYp;
  for (const double t : {0.0, 1234.5, 43200.0, 86000.25}) {
    const Mat3 ours = itrs_from_gcrs(eop, t);
    const Mat3 ref = reference_c2t(kCookbookUtcJd, t / 86400.0, kCookbookDut1, kCookbookXp, kCookbookYp);
    // Rounding of the two-part dates only (the same split is used): ~1e-15.
    EXPECT_LT((ours - ref).cwiseAbs().maxCoeff(), 1e-12) << "t = " << t;
    EXPECT_LT(rotation_difference(ours, ref).norm(), 1e-12) << "t = " << t;
  }
}

TEST(EarthOrientationReference, EachParameterActsWhereTheIersSaysItDoes) {
  // The effect of each parameter from its definition, not from ERFA's code.
  EarthOrientationParams a;
  a.epoch_jd_utc = kCookbookUtcJd;
  a.tai_minus_utc_s = kCookbookTaiMinusUtc;
  auto turn = [&](const EarthOrientationParams& b) {
    return rotation_difference(itrs_from_gcrs(b, 0.0), itrs_from_gcrs(a, 0.0));
  };

  // UT1: the Earth turns about the pole at the ERA rate, 1.00273781191135448
  // turns per UT1 day (IERS Conventions 2010, eq. 5.15); C(b) C(a)^T = R3(ERA)
  // as a frame rotation, i.e. rot_exp(-dERA z_J).
  EarthOrientationParams b = a;
  b.ut1_minus_utc_s = 1.0;
  const double era_rate = 2.0 * kPi * 1.00273781191135448 / 86400.0;
  const Vec3 d_ut1 = turn(b);
  EXPECT_NEAR(d_ut1.z(), -era_rate, 1e-12);
  EXPECT_LT(d_ut1.head<2>().norm(), 1e-9);  // the CIP is within 1e-6 rad of z_J

  // TT enters only through precession-nutation: 1 s of TT moves C_JI by about
  // 50"/yr / 3.16e7 s ~ 1.6e-6 arcsec (7.7e-12 rad), not by the 7.3e-5 rad of
  // a second of Earth rotation.
  b = a;
  b.tai_minus_utc_s += 1.0;
  const double d_tt = turn(b).norm();
  EXPECT_GT(d_tt, 1e-13);
  EXPECT_LT(d_tt, 1e-10);

  // Polar motion: [ITRS] = W [TIRS], W = R1(-yp) R2(-xp) R3(s') with R_k the
  // frame rotations of the SOFA documentation (R_k(phi) = rot_exp(-phi axis_k)).
  // To first order W = rot_exp((yp, xp, -s')): xp turns about +y_J, yp about +x_J.
  const double p = 1e-6;
  b = a;
  b.xp_rad = p;
  const Vec3 d_xp = turn(b);
  b = a;
  b.yp_rad = p;
  const Vec3 d_yp = turn(b);
  EXPECT_NEAR(d_xp.y(), p, 1e-13);
  EXPECT_NEAR(d_yp.x(), p, 1e-13);
  EXPECT_LT(std::abs(d_xp.x()) + std::abs(d_xp.z()) + std::abs(d_yp.y()) + std::abs(d_yp.z()), 1e-13);
}
