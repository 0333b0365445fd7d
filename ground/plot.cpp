#include "calib/ground/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <utility>

#include <spawn.h>
#include <sys/wait.h>

extern char** environ;

namespace calib::ground {

namespace {

// A gnuplot single-quoted string: a quote is written twice, and a line break
// (which would end the command and start another) becomes a space.
std::string gnuplot_quoted(const std::string& s) {
  std::string out = "'";
  for (const char c : s) {
    if (c == '\'') {
      out += "''";
    } else if (c == '\n' || c == '\r') {
      out += ' ';
    } else {
      out += c;
    }
  }
  return out + "'";
}

// Runs gnuplot on a script with an argument vector, no shell in between.
void run_gnuplot(const std::string& script) {
  std::string prog = "gnuplot";
  std::string arg = script;
  char* argv[] = {prog.data(), arg.data(), nullptr};
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, "gnuplot", nullptr, nullptr, argv, environ);
  if (rc != 0) throw std::runtime_error("cannot start gnuplot for " + script);
  int status = 0;
  if (waitpid(pid, &status, 0) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error("gnuplot failed on " + script);
  }
}

}  // namespace

void write_convergence_plot(const std::vector<ConvergencePoint>& points, const std::string& title,
                            const std::string& csv_path, const std::string& png_path,
                            const std::string& csv_comments) {
  {
    std::ofstream csv(csv_path);
    if (!csv) throw std::runtime_error("cannot write " + csv_path);
    csv << csv_comments << "t_s,markers,err1_arcsec,err2_arcsec,err3_arcsec,sigma1_arcsec,sigma2_arcsec,sigma3_arcsec\n";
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
       << "set output " << gnuplot_quoted(png_path) << "\n"
       << "set datafile separator ','\n"
       << "set key top right\n"
       << "set grid\n"
       << "set multiplot layout 3,1 title " << gnuplot_quoted(title) << "\n";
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
         << "plot " << gnuplot_quoted(csv_path) << " every ::1 using 2:(3*$" << s << "):(-3*$" << s
         << ") with filledcurves lc rgb '#c8d8f0' title '+-3 sigma (P)', \\\n"
         << "     '' every ::1 using 2:" << e << " with linespoints pt 7 ps 0.4 lc rgb '#b00000' title 'error'\n";
    }
    gp << "unset multiplot\n";
  }
  std::remove(png_path.c_str());  // a PNG of an earlier run must not pass for this one
  run_gnuplot(gp_path);
  if (!std::ifstream(png_path)) throw std::runtime_error("gnuplot wrote no " + png_path);
}

void write_tracking_plot(const std::string& csv_path, const std::string& png_path, const std::string& title,
                         const std::vector<std::pair<int, std::string>>& methods, double first_days,
                         double last_days) {
  const std::string gp_path = png_path + ".gp";
  {
    std::ofstream gp(gp_path);
    if (!gp) throw std::runtime_error("cannot write " + gp_path);
    const std::string csv = gnuplot_quoted(csv_path);
    const char* colours[] = {"#0040b0", "#b00000", "#008000", "#a06000"};
    gp << "set terminal pngcairo size 1200,1000 font 'Sans,10' noenhanced\n"
       << "set output " << gnuplot_quoted(png_path) << "\n"
       << "set datafile separator ','\n"
       << "set key top right\n"
       << "set grid\n"
       << "set xrange [" << first_days << ":" << last_days << "]\n"
       << "set multiplot layout 3,1 title " << gnuplot_quoted(title) << "\n";
    for (int i = 0; i < 3; ++i) {
      const int truth = 3 + i, est = 6 + i, sig = 9 + i;
      gp << "set ylabel 'theta" << i + 1 << " [arcsec]'\n";
      if (i == 2) gp << "set xlabel 'days from the epoch'\n";
      gp << "plot ";
      for (std::size_t m = 0; m < methods.size(); ++m) {
        gp << (m == 0 ? "" : "     ") << csv << " index " << methods[m].first << " using ($2/86400):" << est
           << ":(3*$" << sig << ") with yerrorbars pt 7 ps 0.4 lc rgb '" << colours[m % 4] << "' title "
           << gnuplot_quoted(methods[m].second + " +-3 sigma") << ", \\\n";
      }
      gp << "     " << csv << " index 0 using ($2/86400):" << truth
         << " with points pt 7 ps 0.5 lc rgb 'black' title 'truth'";
      gp << "\n";
    }
    gp << "unset multiplot\n";
  }
  std::remove(png_path.c_str());
  run_gnuplot(gp_path);
  if (!std::ifstream(png_path)) throw std::runtime_error("gnuplot wrote no " + png_path);
}

void write_residual_plot(const std::string& csv_path, const std::string& png_path, const std::string& title) {
  const std::string gp_path = png_path + ".gp";
  {
    std::ofstream gp(gp_path);
    if (!gp) throw std::runtime_error("cannot write " + gp_path);
    const std::string csv = gnuplot_quoted(csv_path);
    gp << "set terminal pngcairo size 1000,800 font 'Sans,10' noenhanced\n"
       << "set output " << gnuplot_quoted(png_path) << "\n"
       << "set datafile separator ','\n"
       << "set key top right\n"
       << "set grid\n"
       << "set ylabel 'residual [um]'\n"
       << "set multiplot layout 2,1 title " << gnuplot_quoted(title) << "\n";
    // Column 1 is the image's ordinal, column 3 the marker id; 5, 6 the residual, 9 the outlier flag.
    for (const auto& [col, label] : {std::pair{1, "image (in time order)"}, std::pair{3, "marker id"}}) {
      gp << "set xlabel '" << label << "'\n"
         << "plot " << csv << " every ::1 using " << col << ":5 with points pt 7 ps 0.5 lc rgb '#b00000' title 'x', \\\n"
         << "     '' every ::1 using " << col << ":6 with points pt 7 ps 0.5 lc rgb '#0040b0' title 'y', \\\n"
         << "     '' every ::1 using " << col << ":($9 > 0 ? $5 : 1/0) with points pt 6 ps 2 lc rgb 'black' "
         << "title 'outlier', \\\n"
         << "     '' every ::1 using " << col << ":($9 > 0 ? $6 : 1/0) with points pt 6 ps 2 lc rgb 'black' notitle\n";
    }
    gp << "unset multiplot\n";
  }
  std::remove(png_path.c_str());
  run_gnuplot(gp_path);
  if (!std::ifstream(png_path)) throw std::runtime_error("gnuplot wrote no " + png_path);
}

}  // namespace calib::ground
