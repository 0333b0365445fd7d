#pragma once
// One Monte Carlo variant: what the sensors report (in the core's sample
// types, exactly what the flight task and the ground estimators consume) and
// the truth it was generated from (for scoring only; no estimator may read it).
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "calib/core/camera.hpp"
#include "calib/core/earth_orientation.hpp"
#include "calib/core/sensor_samples.hpp"
#include "calib/core/types.hpp"
#include "calib/sim/motion.hpp"

namespace calib::sim {

struct ExposureTruth {
  std::uint32_t image_id{0};   // 100 * area_index + image_number
  int area_index{0};           // 1-based
  int image_number{0};         // 1..images_per_pass
  double t_s{0.0};
  double yaw_rad{0.0};
  Mat3 C_JE{Mat3::Identity()}; // true star-tracker attitude in J
  Mat3 C_JK{Mat3::Identity()}; // true camera attitude in J
  Mat3 C_JI{Mat3::Identity()};
  Vec3 R_J{Vec3::Zero()};
  Vec3 V_J{Vec3::Zero()};
  Vec3 aim_J{Vec3::Zero()};    // ground point the true optical axis goes through
  double off_nadir_rad{0.0};   // angle of the optical axis from the geodetic nadir
  Vec3 theta{Vec3::Zero()};    // true misalignment at the exposure, rad (Truth::theta unless it moves)
};

struct MarkerTruth {
  std::uint32_t marker_id{0};  // 100 * area_index + k
  int area_index{0};
  int k{0};
  int col{0};
  int row{0};
  Vec3 r_J{Vec3::Zero()};
};

struct Truth {
  Vec3 theta{Vec3::Zero()};        // rad: C_EK = rot_exp(theta) C*_EK (at t = 0 if it moves)
  Mat3 C_EK{Mat3::Identity()};
  double focal_length_m{0.0};      // true f
  double focal_length_model_m{0.0};  // f*
  std::vector<ExposureTruth> exposures;  // time-sorted
  std::vector<MarkerTruth> markers;      // every marker of every imaged area, by id
  bool moving{false};                    // [misalignment.motion] set: theta(t) is `motion`
  MisalignmentMotion motion{};           // theta(t); theta(0) = theta
};

struct VariantSummary {
  std::size_t centroids_reported{0};
  std::size_t centroids_off_detector{0};  // (image, marker) pairs not reported
  std::vector<std::pair<std::uint32_t, std::uint32_t>> off_detector;  // (image_id, marker_id)
};

struct VariantData {
  std::uint64_t seed{0};
  std::uint64_t k{0};
  bool referencing{false};  // true: the separate geo-referencing pass

  // Sensor outputs, time-sorted; ties by tracker_id / image_id then marker_id.
  std::vector<StarTrackerSample> star_tracker;
  std::vector<GpsFix> gps;
  std::vector<MarkerCentroid> centroids;
  std::vector<CatalogueEntry> catalogue;  // by marker_id; empty for the referencing pass

  // What the estimators are given a priori.
  CameraModel camera_model{};            // focal length f*, true detector size
  Mat3 C_EK_model{Mat3::Identity()};     // C*_EK
  EarthOrientationParams eop{};
  int n_trackers{1};
  std::vector<std::uint32_t> calibration_marker_ids;  // markers_for_calibration in every area
  std::uint32_t referencing_object_id{0};              // e.g. 207 (area B, marker 7)

  Truth truth;
  VariantSummary summary;
};

}  // namespace calib::sim
