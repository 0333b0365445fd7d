#include <gtest/gtest.h>

#include <cmath>

#include "calib/core/camera.hpp"

using namespace calib;

namespace {
CameraModel camera() { return CameraModel{6.0, 0.1, 0.08}; }
}  // namespace

TEST(Camera, CentreIsOpticalAxis) {
  const Result<Vec3> e = line_of_sight(camera(), 0.0, 0.0);
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e.value, Vec3(0, 0, 1));
}

TEST(Camera, ProjectionRoundTrip) {
  const CameraModel cam = camera();
  for (double x : {-0.09, -0.01, 0.0, 0.03, 0.099}) {
    for (double y : {-0.079, 0.0, 0.05}) {
      const Result<Vec3> e = line_of_sight(cam, x, y);
      ASSERT_TRUE(e.ok());
      EXPECT_NEAR(e.value.norm(), 1.0, 1e-15);
      const Result<Vec2> p = project_to_focal_plane(cam, 3.7 * e.value);  // any length
      ASSERT_TRUE(p.ok());
      EXPECT_NEAR(p.value.x(), x, 1e-16);
      EXPECT_NEAR(p.value.y(), y, 1e-16);
    }
  }
  // Sign: a point seen at +x on the focal plane has a line of sight with +x (no inversion in e_K).
  EXPECT_GT(line_of_sight(cam, 0.05, 0.0).value.x(), 0.0);
}

TEST(Camera, RejectsBadInput) {
  const CameraModel cam = camera();
  EXPECT_EQ(line_of_sight(cam, std::nan(""), 0.0).status, Status::kNonFinite);
  EXPECT_EQ(line_of_sight(cam, 0.0, INFINITY).status, Status::kNonFinite);
  EXPECT_EQ(line_of_sight(cam, 0.1001, 0.0).status, Status::kOffFocalPlane);
  EXPECT_EQ(line_of_sight(cam, 0.0, -0.0801).status, Status::kOffFocalPlane);
  EXPECT_EQ(line_of_sight(CameraModel{0.0, 0.1, 0.1}, 0.0, 0.0).status, Status::kBadParameter);
  EXPECT_EQ(line_of_sight(CameraModel{-6.0, 0.1, 0.1}, 0.0, 0.0).status, Status::kBadParameter);
  EXPECT_EQ(project_to_focal_plane(cam, Vec3(0, 0, -1)).status, Status::kOffFocalPlane);
  EXPECT_EQ(project_to_focal_plane(cam, Vec3(0, 0, 0)).status, Status::kOffFocalPlane);
  EXPECT_EQ(project_to_focal_plane(cam, Vec3(1, 0, 1)).status, Status::kOffFocalPlane);
}
