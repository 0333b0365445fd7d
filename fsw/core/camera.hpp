#pragma once
// Pinhole camera model (method.md section 2). Frame K: z along the optical axis,
// pointing away from the scene. The image of a ground point lies on the focal
// plane z = +f, and the unit vector from the point to the projection centre is
//   e_K = [x, y, f]^T / |[x, y, f]|.
#include "calib/core/status.hpp"
#include "calib/core/types.hpp"

namespace calib {

struct CameraModel {
  double focal_length_m{6.0};    // f (model value f* in the estimator)
  double half_width_x_m{0.4};    // detector half-size along x
  double half_width_y_m{0.4};    // detector half-size along y
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.focal_length_m, s.half_width_x_m, s.half_width_y_m);
  }

  // Checks the parameters themselves (positive, finite).
  [[nodiscard]] Status validate() const;
};

// Focal-plane centroid (x, y) -> e_K. Rejects non-finite input and centroids
// outside the detector.
Result<Vec3> line_of_sight(const CameraModel& cam, double x_m, double y_m);

// The inverse, used by the simulator: a direction e_K (from the scene point to
// the projection centre, any length) -> focal-plane coordinates. Fails for a
// direction that does not reach the focal plane (e_K.z <= 0) or lands off it.
Result<Vec2> project_to_focal_plane(const CameraModel& cam, const Vec3& e_K);

}  // namespace calib
