#include "calib/core/camera.hpp"

#include <cmath>

namespace calib {

Status CameraModel::validate() const {
  const bool finite = std::isfinite(focal_length_m) && std::isfinite(half_width_x_m) &&
                      std::isfinite(half_width_y_m);
  if (!finite) return Status::kNonFinite;
  if (focal_length_m <= 0.0 || half_width_x_m <= 0.0 || half_width_y_m <= 0.0) {
    return Status::kBadParameter;
  }
  return Status::kOk;
}

Result<Vec3> line_of_sight(const CameraModel& cam, double x_m, double y_m) {
  if (!std::isfinite(x_m) || !std::isfinite(y_m)) return Result<Vec3>::failure(Status::kNonFinite);
  const Status cs = cam.validate();
  if (cs != Status::kOk) return Result<Vec3>::failure(cs);
  if (std::abs(x_m) > cam.half_width_x_m || std::abs(y_m) > cam.half_width_y_m) {
    return Result<Vec3>::failure(Status::kOffFocalPlane);
  }
  return Result<Vec3>::success(Vec3(x_m, y_m, cam.focal_length_m).normalized());
}

Result<Vec2> project_to_focal_plane(const CameraModel& cam, const Vec3& e_K) {
  if (!e_K.allFinite()) return Result<Vec2>::failure(Status::kNonFinite);
  const Status cs = cam.validate();
  if (cs != Status::kOk) return Result<Vec2>::failure(cs);
  if (!(e_K.z() > 0.0)) return Result<Vec2>::failure(Status::kOffFocalPlane);
  const Vec2 p(cam.focal_length_m * e_K.x() / e_K.z(), cam.focal_length_m * e_K.y() / e_K.z());
  if (std::abs(p.x()) > cam.half_width_x_m || std::abs(p.y()) > cam.half_width_y_m) {
    return Result<Vec2>::failure(Status::kOffFocalPlane);
  }
  return Result<Vec2>::success(p);
}

}  // namespace calib
