#pragma once
// Convergence plots (gnuplot, PNG): the error of theta_hat per axis against
// the number of marker updates, with the +-3 sigma band from P.
#include <string>
#include <utility>
#include <vector>

#include "calib/core/types.hpp"

namespace calib::ground {

struct ConvergencePoint {
  double t_s{0.0};
  int markers{0};        // marker updates so far
  Vec3 error_arcsec{Vec3::Zero()};   // the residual error rot_log(C_true C_est^T), as in every report
  Vec3 sigma_arcsec{Vec3::Zero()};   // sqrt(diag P)
};

// Writes `csv_path` (`csv_comments`, calib/ground/provenance.hpp, then one row
// per point) and renders `png_path` with gnuplot.
// Throws std::runtime_error if gnuplot is missing or fails.
void write_convergence_plot(const std::vector<ConvergencePoint>& points, const std::string& title,
                            const std::string& csv_path, const std::string& png_path,
                            const std::string& csv_comments);

// Renders the residual CSV of calib-ground solve (columns image_ordinal,
// image_id, marker_id, t_s, dx_um, dy_um, dx_arcsec, dy_arcsec, outlier) as
// two panels, per image and per marker, outliers circled. Throws like the above.
// Renders the track CSV of calib-ground campaign (one gnuplot data block per
// method, columns method, t_s, truth1..3, est1..3, sigma1..3, arcsec): per axis,
// the truth, the methods at the given block indices with +-3 sigma bars, against
// days, over [first_days, last_days].
void write_tracking_plot(const std::string& csv_path, const std::string& png_path, const std::string& title,
                         const std::vector<std::pair<int, std::string>>& methods, double first_days,
                         double last_days);

void write_residual_plot(const std::string& csv_path, const std::string& png_path, const std::string& title);

}  // namespace calib::ground
