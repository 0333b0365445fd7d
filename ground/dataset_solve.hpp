#pragma once
// `calib-ground solve DIR`: calibration from a data set (docs/data-format.md)
// with the project's estimators, as a user with measured data would run it.
//
//   known markers (a catalogue): lsq_iterated - the fully weighted iterated
//     batch of (10) - and onboard - the flight task replayed in-process on the
//     rig's ticks (ground/onboard_replay.hpp), its default filter tuned from
//     the set's sensor specification;
//   unknown markers (no catalogue): bundle_adjustment of the set's
//     calibration markers (ground/bundle_adjustment.hpp, default options).
//
// Each method's theta_hat, C_EK, covariance and sigma; the fit's chi-square
// against its degrees of freedom; per observation the centroid residual
// (measured minus predicted at the method's C_EK, on the model camera f*, with
// the measured attitude and position) in micrometres and arcsec (over f*).
//
// Outliers (the stated robust test): pooling the x and y residual components
// of the first method, m = their median and s = 1.4826 MAD (the MAD's
// Gaussian-consistent scale), floored at the specified centroid sigma; an
// observation is an outlier if either of its components is more than k s from
// m (default k = 5: a Gaussian component exceeds it with probability 6e-7).
// If any is flagged, every method is run again without those observations.
#include <cstdint>
#include <iosfwd>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "calib/core/types.hpp"
#include "calib/ground/tracking_score.hpp"
#include "calib/sim/dataset.hpp"

namespace calib::ground {

struct ObservationResidual {
  std::uint32_t image_id{0};
  std::uint32_t marker_id{0};
  double t_s{0.0};
  Vec2 um{Vec2::Zero()};      // measured - predicted, focal plane, micrometres
  Vec2 arcsec{Vec2::Zero()};  // the same over f*, arcsec
  bool outlier{false};
};

struct MethodSolution {
  std::string method;
  Vec3 theta_rad{Vec3::Zero()};      // rot_log(C_EK C*_EK^T)
  Mat3 C_EK{Mat3::Identity()};
  Mat3 covariance_rad2{Mat3::Zero()};
  Vec3 sigma_arcsec{Vec3::Zero()};
  double chi_square{0.0};
  int dof{0};
  bool converged{false};
  int iterations{0};
  std::optional<Vec3> error_arcsec;      // rot_log(C_EK(true) C_EK^T), with truth (theta at t = 0 if it moves)
  std::optional<Vec3> error_over_sigma;  // per axis
  std::vector<ObservationResidual> residuals;
  // The estimate after each image (onboard); empty: the one estimate above throughout.
  std::vector<TrackedTheta> track;
  // With a moving truth (the set's truth_theta): the track's error at every image that has a truth.
  std::optional<TrackingStats> tracking;
};

struct SolveOptions {
  double outlier_k{5.0};
};

struct SolveResult {
  std::string dataset;
  std::string summary;       // sim::summary of the set
  bool known_markers{false};
  double outlier_k{5.0};
  double robust_scale_um{0.0};  // s of the test
  double median_um{0.0};        // m of the test
  std::vector<MethodSolution> all;                       // every observation
  std::vector<std::pair<std::uint32_t, std::uint32_t>> outliers;  // (image, marker)
  std::vector<MethodSolution> without_outliers;          // empty when none was flagged
  std::map<std::string, std::size_t> rejected;           // centroids assemble() could not use, by reason
};

SolveResult solve_dataset(const sim::DataSet& d, const SolveOptions& opt = {});

void print_solve(std::ostream& os, const SolveResult& r);
// The report as JSON (every number of print_solve, and every residual).
void write_solve_json(const std::string& path, const SolveResult& r);
// The residuals of the first method (all observations) as CSV, and their plot
// per image and per marker (PNG through gnuplot).
void write_solve_plot(const std::string& csv_path, const std::string& png_path, const SolveResult& r);
// A set with a moving truth (truth_theta.csv): every method's track beside the
// truth as the campaign's track CSV (write_track_csv: the onboard replay after
// each image, a batch's one estimate at every image), and, png_path not
// empty, its plot (the onboard replay and lsq_iterated).
void write_solve_track(const std::string& csv_path, const std::string& png_path, const SolveResult& r,
                       const sim::DataSet& set);

}  // namespace calib::ground
