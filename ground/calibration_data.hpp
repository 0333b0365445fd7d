#pragma once
// What the ground estimators work on: one record per image with the sensor data
// interpolated to its exposure time by the flight code's own functions
// (fsw/task/interpolation.hpp), and the marker sightings of that image.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "calib/core/camera.hpp"
#include "calib/core/types.hpp"
#include "calib/sim/variant.hpp"

namespace calib::ground {

struct Sighting {
  std::uint32_t marker_id{0};
  double x_m{0.0};
  double y_m{0.0};
  Vec3 e_K{Vec3::UnitZ()};  // line of sight through the model camera (f*)
};

struct ImageData {
  std::uint32_t image_id{0};
  int area_index{0};
  double t_s{0.0};
  Mat3 C_JE{Mat3::Identity()};  // star tracker(s), interpolated and averaged, in J
  Vec3 R_J{Vec3::Zero()};       // GPS, interpolated
  std::vector<Sighting> sightings;
};

struct CalibrationData {
  std::vector<ImageData> images;             // exposure-time order
  std::map<std::uint32_t, Vec3> catalogue;   // known markers (empty: unknown-marker case)
  CameraModel camera{};                      // model camera (f*)
  Mat3 C_EK_model{Mat3::Identity()};         // C*_EK
  // Centroids that could not be used, by reason (interpolation failure, off the
  // detector, ...): reported, never silently dropped.
  std::map<std::string, std::size_t> rejected;

  [[nodiscard]] std::size_t sighting_count() const;
};

// Sensor data of a variant -> CalibrationData (what an analyst would have).
CalibrationData assemble(const sim::VariantData& v);

// The same images and sightings built from the truth (true attitude, position,
// camera, marker positions, no noise): the point where the bound is evaluated.
CalibrationData assemble_truth(const sim::VariantData& v);

}  // namespace calib::ground
