#pragma once
// The marker-pair angle (docs/conventions.md "Marker-pair angle"): the
// theta-independent consistency check of two markers seen in one image.
// Implemented in measurement.cpp with the other measurement models.
#include "calib/core/camera.hpp"
#include "calib/core/status.hpp"
#include "calib/core/types.hpp"

namespace calib {

// The angle between two markers' lines of sight in one image, seen twice
// (docs/conventions.md "Marker-pair angle"): in the camera frame, between the
// unit vectors e_K of their centroids through the model camera (line_of_sight),
// and in J, between the directions from their catalogue positions to the
// spacecraft (GPS position at the exposure). Neither C_EK nor the star tracker
// enters, so the residual psi_K - psi_J does not depend on theta: a gross
// centroid error or a misidentified marker shows whatever the filter believes.
// Its sigma is linearised from the sensor noise: per focal-plane coordinate of
// each centroid, the focal-length scale error s = f*/f - 1 (shared by the two
// lines; for a small field it moves psi_K by about -psi s, the main term), the
// GPS error (per axis) and each marker's catalogue error (per axis).
struct PairAngleNoise {
  double image_sigma_m{0.0};      // per focal-plane coordinate
  double focal_rel_sigma{0.0};    // f*/f - 1
  double gps_sigma_m{0.0};        // per axis
  double catalogue_sigma_m{0.0};  // per axis
  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.image_sigma_m, s.focal_rel_sigma, s.gps_sigma_m, s.catalogue_sigma_m);
  }
  [[nodiscard]] Status validate() const;  // finite, >= 0
};

// Below this (0.2 mas) the sigma is floored, so that a noise-free
// specification still gives a finite test; far below any sensor here, far above
// the rounding of the two angles.
inline constexpr double kPairAngleSigmaFloorRad = 1e-9;

// Lines of sight closer than this (0.2 mas) have no direction between them.
// Both sides so: nothing to compare (kZeroVector). One side only (a marker
// reported at its partner's image, two catalogue entries at one place): the
// residual is tested, with that side's sensitivities zero and its terms of the
// sigma at their bound (centroid and catalogue |t| = 1, focal scale and GPS 0).
inline constexpr double kMinPairAngleRad = 1e-9;

// The residual, its sigma and its sensitivities: d(residual)/d(measured input),
// every error "measured minus true" as in known_marker_sensitivities().
struct MarkerPairAngle {
  double camera_rad{0.0};    // psi_K
  double ground_rad{0.0};    // psi_J
  double residual_rad{0.0};  // psi_K - psi_J
  double sigma_rad{0.0};     // of the residual, from PairAngleNoise (at least kPairAngleSigmaFloorRad)
  Vec2 centroid_a{Vec2::Zero()};   // d/d(x_a, y_a)
  Vec2 centroid_b{Vec2::Zero()};   // d/d(x_b, y_b)
  double focal_scale{0.0};         // d/ds, f* = f (1 + s)
  Vec3 spacecraft{Vec3::Zero()};   // d/dR_J
  Vec3 marker_a{Vec3::Zero()};     // d/dr_a (catalogue)
  Vec3 marker_b{Vec3::Zero()};     // d/dr_b
};
// Fails for non-finite input, a centroid off the focal plane (line_of_sight),
// a marker at the spacecraft and a pair closer than kMinPairAngleRad on both sides.
Result<MarkerPairAngle> marker_pair_angle(const CameraModel& camera, const Vec2& centroid_a, const Vec2& centroid_b,
                                          const Vec3& R_J, const Vec3& r_a, const Vec3& r_b,
                                          const PairAngleNoise& noise);

}  // namespace calib
