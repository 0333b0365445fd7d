// Boundary cases next to the ones the main tests use, where a comparison with
// the wrong constant or the wrong strictness would pass them.
#include <gtest/gtest.h>

#include <cmath>

#include "calib/core/camera.hpp"
#include "calib/core/rotations.hpp"

using namespace calib;

TEST(Boundaries, DirectionsBehindTheCameraAreNeverProjected) {
  const CameraModel cam{6.0, 0.1, 0.08};
  // Behind the detector plane (e_z < 0) but close to the negative axis: the
  // pinhole formula would put them inside the detector, mirrored.
  for (const double z : {-1.0, -0.5, -0.1}) {
    const Vec3 e = Vec3(1e-4, -2e-4, z).normalized();
    ASSERT_LT(std::abs(cam.focal_length_m * e.x() / e.z()), cam.half_width_x_m);
    EXPECT_EQ(project_to_focal_plane(cam, e).status, Status::kOffFocalPlane) << z;
  }
  // In the plane of the detector: never in view either.
  EXPECT_EQ(project_to_focal_plane(cam, Vec3(1.0, 0.0, 0.0)).status, Status::kOffFocalPlane);
  // Just in front, on the detector: projected.
  EXPECT_EQ(project_to_focal_plane(cam, Vec3(1e-4, -2e-4, 1.0).normalized()).status, Status::kOk);
}

// Below 1e-4 rad rot_exp switches to its Taylor series: on that side of the
// switch it must still be the closed form, to rounding (the series' truncation
// is below 1e-20; a wrong coefficient shows as ~th^3: 2e-14 at 5e-5 rad).
TEST(Boundaries, SmallAngleSeriesIsTheClosedForm) {
  const Vec3 axis = Vec3(0.3, -0.5, 0.8).normalized();
  for (const double th : {1e-7, 1e-6, 1e-5, 5e-5, 9.9e-5, 1.01e-4}) {
    const Mat3 closed = Eigen::AngleAxisd(th, axis).toRotationMatrix();
    EXPECT_LT((rot_exp(th * axis) - closed).cwiseAbs().maxCoeff(), 4.5e-16) << th;  // 2 ulp of 1
  }
}
