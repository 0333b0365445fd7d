#pragma once
// Geo-referencing of an unknown ground object after calibration (method.md
// section 6, [interpretation]): least-squares intersection (core triangulate,
// eq. 2 generalised to n lines) of the lines of sight of every image of the
// object, built with the refined C_EK.
#include <cstdint>
#include <optional>

#include "calib/core/types.hpp"
#include "calib/ground/calibration_data.hpp"

namespace calib::ground {

struct GeoreferenceResult {
  Vec3 r_J{Vec3::Zero()};
  int lines{0};
};

// nullopt if the object is seen in fewer than two images or the geometry is singular.
std::optional<GeoreferenceResult> georeference(const CalibrationData& d, std::uint32_t object_id,
                                               const Mat3& C_EK);

}  // namespace calib::ground
