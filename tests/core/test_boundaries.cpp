// Boundary cases next to the ones the main tests use, where a comparison with
// the wrong constant or the wrong strictness would pass them.
#include <gtest/gtest.h>

#include <cmath>

#include "calib/core/camera.hpp"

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
