#pragma once
// Linear propagation of the sensor error model (SensorNoise) into anything
// computed from a set of images, by central differences with one-sigma steps
// of every independent error source: each image's star tracker (about each E
// axis: C_JE(true) = C_JE(measured) rot_exp(eps)) and GPS position (each J
// axis), each centroid (x, y), and the focal scale f*. The unknown-marker rows
// (the variance of z) and the geo-referencing bound (the covariance of r_J)
// both use it, on their own inputs.
#include <cstddef>

#include "calib/core/rotations.hpp"
#include "calib/core/types.hpp"
#include "calib/sim/sensor_noise.hpp"

namespace calib::ground {

// One independent error source.
struct SensorErrorSource {
  enum class Kind { kStarTracker, kGps, kCentroid, kFocalScale };
  Kind kind{Kind::kStarTracker};
  std::size_t image{0};     // kStarTracker, kGps, kCentroid
  std::size_t centroid{0};  // kCentroid: which centroid of the image
  int axis{0};              // E axis (kStarTracker), J axis (kGps), 0: x, 1: y (kCentroid)
};

// `Access` reaches the readings of `Inputs` (static functions):
//   images(in), image(in, i)                   images; an image has C_JE (Mat3) and R_J (Vec3)
//   centroids(in, i), centroid(in, i, k)       centroids of image i; one has x_m, y_m
//   scale_focal_length(in, factor)             f of the camera `in` is computed with *= factor
//   moved(in, source)                          re-derives what depends on the moved reading
template <class Access, class Inputs>
void move_reading(Inputs& in, const SensorErrorSource& s, double step) {
  using Kind = SensorErrorSource::Kind;
  switch (s.kind) {
    case Kind::kStarTracker: {
      auto& im = Access::image(in, s.image);
      im.C_JE = im.C_JE * rot_exp(Vec3::Unit(s.axis) * step);
      break;
    }
    case Kind::kGps: Access::image(in, s.image).R_J(s.axis) += step; break;
    case Kind::kCentroid: {
      auto& c = Access::centroid(in, s.image, s.centroid);
      (s.axis == 0 ? c.x_m : c.y_m) += step;
      break;
    }
    case Kind::kFocalScale: Access::scale_focal_length(in, 1.0 + step); break;
  }
  Access::moved(in, s);
}

// Calls difference(source, plus, minus) for every source with a non-zero
// sigma, plus and minus being `nominal` moved by +sigma and -sigma. Order: per
// image, per axis the star tracker then GPS, then the image's centroids (x, y
// of each); the focal scale last.
template <class Access, class Inputs, class Difference>
void propagate_sensor_errors(const Inputs& nominal, const SensorNoise& n, Difference&& difference) {
  using Kind = SensorErrorSource::Kind;
  const auto both = [&](const SensorErrorSource& s, double sigma) {
    Inputs plus = nominal, minus = nominal;
    move_reading<Access>(plus, s, sigma);
    move_reading<Access>(minus, s, -sigma);
    difference(s, static_cast<const Inputs&>(plus), static_cast<const Inputs&>(minus));
  };
  for (std::size_t i = 0; i < Access::images(nominal); ++i) {
    for (int a = 0; a < 3; ++a) {
      if (n.star_tracker_sigma_rad(a) > 0.0) both({Kind::kStarTracker, i, 0, a}, n.star_tracker_sigma_rad(a));
      if (n.gps_sigma_m > 0.0) both({Kind::kGps, i, 0, a}, n.gps_sigma_m);
    }
    if (n.image_sigma_m <= 0.0) continue;
    for (std::size_t k = 0; k < Access::centroids(nominal, i); ++k) {
      for (int c = 0; c < 2; ++c) both({Kind::kCentroid, i, k, c}, n.image_sigma_m);
    }
  }
  if (n.focal_rel_sigma > 0.0) both({Kind::kFocalScale, 0, 0, 0}, n.focal_rel_sigma);
}

}  // namespace calib::ground
