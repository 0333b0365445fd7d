#include "calib/ground/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

namespace calib::ground {

void write_convergence_plot(const std::vector<ConvergencePoint>& points, const std::string& title,
                            const std::string& csv_path, const std::string& png_path) {
  {
    std::ofstream csv(csv_path);
    if (!csv) throw std::runtime_error("cannot write " + csv_path);
    csv << "t_s,markers,err1_arcsec,err2_arcsec,err3_arcsec,sigma1_arcsec,sigma2_arcsec,sigma3_arcsec\n";
    csv.precision(10);
    for (const auto& p : points) {
      csv << p.t_s << "," << p.markers;
      for (int i = 0; i < 3; ++i) csv << "," << p.error_arcsec(i);
      for (int i = 0; i < 3; ++i) csv << "," << p.sigma_arcsec(i);
      csv << "\n";
    }
  }
  const std::string gp_path = png_path + ".gp";
  {
    std::ofstream gp(gp_path);
    if (!gp) throw std::runtime_error("cannot write " + gp_path);
    gp << "set terminal pngcairo size 900,900 font 'Sans,10' noenhanced\n"
       << "set output '" << png_path << "'\n"
       << "set datafile separator ','\n"
       << "set key top right\n"
       << "set grid\n"
       << "set multiplot layout 3,1 title '" << title << "'\n";
    for (int i = 0; i < 3; ++i) {
      const int e = 3 + i, s = 6 + i;
      gp << "set ylabel 'theta" << i + 1 << " error [arcsec]'\n";
      if (i == 2) gp << "set xlabel 'marker updates'\n";
      // Clip the y range to the settled band so the first updates (sigma of
      // degrees) do not flatten the plot.
      double span = 1e-3;
      for (std::size_t k = points.size() / 4; k < points.size(); ++k) {
        span = std::max({span, 4.0 * points[k].sigma_arcsec(i), 1.2 * std::abs(points[k].error_arcsec(i))});
      }
      gp << "set yrange [" << -span << ":" << span << "]\n"
         << "plot '" << csv_path << "' every ::1 using 2:(3*$" << s << "):(-3*$" << s
         << ") with filledcurves lc rgb '#c8d8f0' title '+-3 sigma (P)', \\\n"
         << "     '' every ::1 using 2:" << e << " with linespoints pt 7 ps 0.4 lc rgb '#b00000' title 'error'\n";
    }
    gp << "unset multiplot\n";
  }
  const std::string cmd = "gnuplot '" + gp_path + "'";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("gnuplot failed: " + cmd);
}

}  // namespace calib::ground
