#pragma once
// The paper's estimators for unknown markers (tie points), method.md section 4:
// per area, once all e* of the area are computed at a model C_EK, the
// coplanarity rows (5) of the image pairs (i, 13-i) and the double-triangulation
// rows (4) of r* from (i, i+6) and r** from (i, 13-i), for every calibration
// marker. The formulas are the flight core's (coplanarity_row, tie_point_rows);
// this file only pairs images, normalises and solves.
//
// Normalisation (so rows of both kinds can be stacked and weighted alike):
//   (5)  z and h divided by the baseline |R_i - R_j|: z = b^T (e_i x e_j) with a
//        unit b, a dimensionless "miss angle" of the two rays;
//   (4)  z and H divided by the mean slant range of the three images involved:
//        the miss of the two triangulations seen from the spacecraft, radians.
//
//  lsq_once        all rows of all areas at C*_EK, least squares once, equal
//                  weights after normalisation (the paper's LSQ of (4), (5)).
//  paper_observer  the fuzzy observer (9) area after area: all (7) of the area
//                  first, then all (6); rows at the fixed model C*_EK (the
//                  paper's (6), (7) form: the observer takes y = z of the row and
//                  forms the innovation z - h^T theta^(n) itself).
#include <array>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "calib/core/types.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/sim/sensor_noise.hpp"

namespace calib::ground {

// Image numbers are 1-based within an area (image_id % 100).
struct PairingRule {
  std::vector<std::pair<int, int>> coplanarity;  // (i, j): one row of (5)/(7) per pair
  std::vector<std::array<int, 4>> tie_point;     // (a1, a2, b1, b2): r* from (a1, a2), r** from (b1, b2)

  // method.md section 4 [interpretation]: (i, n+1-i) for (5); r* from (i, i+n/2)
  // and r** from (i, n+1-i) for (4); i = 1..n/2. n = 12 in the paper.
  static PairingRule paper(int images_per_pass = 12);
};

enum class UnknownRowKind { kCoplanarity, kTiePoint };

// One scalar row, normalised: z = h^T theta (+ noise), theta the rotation from
// the model C_EK the row was computed at to the truth.
struct UnknownMarkerRow {
  UnknownRowKind kind{UnknownRowKind::kCoplanarity};
  int area_index{0};
  std::uint32_t marker_id{0};
  int component{0};          // 0..2 for the three rows of one (4)
  Vec3 h{Vec3::Zero()};
  double z{0.0};
  double scale_m{1.0};       // the divisor: baseline (5) or slant range (4)
  double variance{0.0};      // of z from the sensor noise model (0 unless requested)
};

struct UnknownRowSet {
  std::vector<UnknownMarkerRow> rows;  // area by area; within an area all (5) then all (4)
  std::size_t skipped{0};              // pairs whose images lack a sighting of the marker
};

// Rows at the model C_EK for the given calibration markers. With `noise`, each
// row's variance is propagated from the sensor error model (star tracker, GPS
// and centroid of every image involved, focal scale) by central differences of
// the same core functions with steps of one sigma, treating rows as independent
// (what the paper's observer assumes).
UnknownRowSet unknown_marker_rows(const CalibrationData& d, const std::vector<std::uint32_t>& marker_ids,
                                  const Mat3& C_EK, const PairingRule& rule = PairingRule::paper(),
                                  const SensorNoise* noise = nullptr);

struct UnknownMarkerEstimate {
  Mat3 C_EK{Mat3::Identity()};
  Vec3 theta{Vec3::Zero()};       // rot_log(C_EK C*_EK^T)
  Mat3 covariance{Mat3::Zero()};  // as the estimator reports it (lsq_once: (H^T H)^-1, unscaled)
  std::size_t rows{0};
};

UnknownMarkerEstimate unknown_lsq_once(const CalibrationData& d, const std::vector<std::uint32_t>& marker_ids,
                                       const PairingRule& rule = PairingRule::paper());

// Tuning of the paper's observer for (6), (7) (see the .cpp for the reasons).
struct PaperObserverTuning {
  Vec3 W_coplanarity{0.001, 0.001, 0.004};   // paper, for (7)
  Vec3 W_tie_point{0.0002, 0.0002, 0.0008};  // paper, for (6)
  double prior_sigma_rad{10.0 * kRadPerArcmin};  // P-(0) = prior^2 E3: theta ~ N(0, 10')
  // W schedule: W_n = W_paper * clamp(c_n / w_reference_rad, w_floor, 1), c_n an
  // exponential average (weight `w_smoothing` on the newest) of the norms of
  // the corrections |dtheta| applied so far.
  double w_reference_rad{10.0 * kRadPerArcsec};
  double w_floor{0.1};
  double w_smoothing{0.2};
  double alpha_floor{1e-24};  // keeps alpha > 0 in noise-free tests
};

UnknownMarkerEstimate unknown_paper_observer(const CalibrationData& d, const std::vector<std::uint32_t>& marker_ids,
                                             const SensorNoise& noise, const PaperObserverTuning& tuning = {},
                                             const PairingRule& rule = PairingRule::paper());

}  // namespace calib::ground
