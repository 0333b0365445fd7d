#include "calib/ground/dataset_solve.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <set>
#include <stdexcept>

#include "calib/core/camera.hpp"
#include "calib/core/rotations.hpp"
#include "calib/core/scoring.hpp"
#include "calib/ground/bundle_adjustment.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/known_marker_lsq.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/ground/plot.hpp"
#include "calib/ground/provenance.hpp"

namespace calib::ground {

namespace {

// Centroid residuals of every sighting of a marker in `positions` at C_EK.
std::vector<ObservationResidual> residuals(const CalibrationData& d, const Mat3& C_EK,
                                           const std::map<std::uint32_t, Vec3>& positions) {
  std::vector<ObservationResidual> out;
  const double f = d.camera.focal_length_m;
  // The model camera without its detector bound: a gross error may predict a
  // point off the detector, and its residual is still wanted.
  CameraModel unbounded = d.camera;
  unbounded.half_width_x_m = unbounded.half_width_y_m = std::numeric_limits<double>::max();
  for (const auto& im : d.images) {
    for (const auto& s : im.sightings) {
      const auto r = positions.find(s.marker_id);
      if (r == positions.end()) continue;
      const Vec3 e_K = C_EK.transpose() * im.C_JE.transpose() * (im.R_J - r->second).normalized();
      const auto p = project_to_focal_plane(unbounded, e_K);
      if (!p.ok()) throw std::runtime_error("marker " + std::to_string(s.marker_id) + " behind the camera in image " +
                                            std::to_string(im.image_id) + " at the solution");
      ObservationResidual o{im.image_id, s.marker_id, im.t_s, Vec2::Zero(), Vec2::Zero(), false};
      o.um = (Vec2(s.x_m, s.y_m) - p.value) * 1e6;
      o.arcsec = (Vec2(s.x_m, s.y_m) - p.value) / f * kArcsecPerRad;
      out.push_back(o);
    }
  }
  return out;
}

// z^T R^-1 z of the rows of (10) at C_EK with the full sensor covariance.
std::pair<double, int> known_marker_chi_square(const CalibrationData& d, const Mat3& C_EK, const SensorNoise& noise) {
  const WeightedNormalEquations w = weighted_normal_equations(linearise_known_markers(d, C_EK, noise));
  return {w.chi_square, w.rows - 3};
}

// The error of a method's track at each image of a moving truth: the onboard
// estimate after the image, a batch's one estimate at every image.
std::vector<TrackedTheta> scored_track(const MethodSolution& m, const sim::DataSet& set) {
  std::vector<TrackedTheta> track = m.track;
  if (track.empty()) {
    for (const sim::ExposureTheta& e : set.truth_theta) {
      track.push_back(TrackedTheta{e.t_s, e.image_id, m.theta_rad, m.covariance_rad2});
    }
  }
  return track;
}

TrackingStats tracking_error(const MethodSolution& m, const sim::DataSet& set) {
  TrackingStats s;
  add_tracking_errors(scored_track(m, set), set.v.C_EK_model, truth_at_exposures(set.truth_theta), s);
  return s;
}

void finish(MethodSolution& m, const sim::DataSet& set) {
  m.theta_rad = rot_log(m.C_EK * set.v.C_EK_model.transpose());
  m.sigma_arcsec = sigma_arcsec(m.covariance_rad2);
  if (!set.has_truth) return;
  m.error_arcsec = calibration_residual_arcsec(set.v.truth.C_EK, m.C_EK);
  m.error_over_sigma = m.error_arcsec->cwiseQuotient(m.sigma_arcsec);
  if (!set.truth_theta.empty()) m.tracking = tracking_error(m, set);
}

std::vector<MethodSolution> solve_known(const sim::DataSet& set, const CalibrationData& d) {
  std::vector<MethodSolution> out;
  {
    const BatchEstimate b = lsq_iterated(d, set.noise);
    MethodSolution m;
    m.method = "lsq_iterated";
    m.C_EK = b.C_EK;
    m.covariance_rad2 = b.covariance;
    m.converged = b.converged;
    m.iterations = b.iterations;
    out.push_back(m);
  }
  {
    const ReplayResult r = replay_task(set, !set.truth_theta.empty());
    MethodSolution m;
    m.method = "onboard";
    m.C_EK = r.estimate.C_EK;
    m.covariance_rad2 = r.estimate.P;
    m.converged = r.estimate.accepted > 0;
    m.iterations = static_cast<int>(r.estimate.accepted);
    for (const CalibrationEstimate& e : r.history) {
      if (e.accepted > 0) m.track.push_back(TrackedTheta{e.t_s, 0, e.theta_hat, e.P});  // not the prior
    }
    out.push_back(m);
  }
  for (MethodSolution& m : out) {
    std::tie(m.chi_square, m.dof) = known_marker_chi_square(d, m.C_EK, set.noise);
    m.residuals = residuals(d, m.C_EK, d.catalogue);
    finish(m, set);
  }
  return out;
}

std::vector<MethodSolution> solve_unknown(const sim::DataSet& set, const CalibrationData& d) {
  const BundleAdjustmentResult b = bundle_adjust(d, set.v.calibration_marker_ids, set.noise);
  MethodSolution m;
    m.method = "bundle_adjustment";
  m.C_EK = b.C_EK;
  m.covariance_rad2 = b.covariance;
  m.converged = b.converged && b.covariance_ok;
  m.iterations = b.iterations;
  // Ceres' cost is half the sum of squared whitened residuals (Huber beyond
  // its scale); the priors of the nuisances count once as data and once as
  // parameters, so the degrees of freedom are the centroid rows less theta
  // and the marker positions.
  m.chi_square = 2.0 * b.final_cost;
  m.dof = 2 * static_cast<int>(b.residual_blocks) - 3 - 3 * static_cast<int>(b.markers.size());
  m.residuals = residuals(d, m.C_EK, b.markers);
  finish(m, set);
  return {m};
}

std::vector<MethodSolution> solve_all(const sim::DataSet& set, const CalibrationData& d) {
  if (d.sighting_count() == 0) throw std::runtime_error("no usable sighting in the data set");
  return set.v.catalogue.empty() ? solve_unknown(set, d) : solve_known(set, d);
}

double median(std::vector<double> x) {
  if (x.empty()) return 0.0;
  const auto mid = x.begin() + static_cast<std::ptrdiff_t>(x.size() / 2);
  std::nth_element(x.begin(), mid, x.end());
  if (x.size() % 2 == 1) return *mid;
  return 0.5 * (*mid + *std::max_element(x.begin(), mid));
}

// The robust test of the header, on the first method's residuals.
void flag_outliers(SolveResult& r, double image_sigma_m) {
  std::vector<ObservationResidual>& res = r.all.front().residuals;
  std::vector<double> c;
  for (const auto& o : res) c.insert(c.end(), {o.um.x(), o.um.y()});
  r.median_um = median(c);
  for (double& x : c) x = std::abs(x - r.median_um);
  r.robust_scale_um = std::max(1.4826 * median(c), image_sigma_m * 1e6);
  for (auto& o : res) {
    o.outlier = ((o.um.array() - r.median_um).abs() > r.outlier_k * r.robust_scale_um).any();
    if (o.outlier) r.outliers.emplace_back(o.image_id, o.marker_id);
  }
}

// The set and its assembly without the flagged observations.
sim::DataSet without(const sim::DataSet& set, const std::set<std::pair<std::uint32_t, std::uint32_t>>& drop) {
  sim::DataSet out = set;
  std::erase_if(out.v.centroids, [&](const MarkerCentroid& c) { return drop.count({c.image_id, c.marker_id}) > 0; });
  return out;
}

nlohmann::json vec_json(const auto& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

nlohmann::json mat_json(const Mat3& m) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) a.push_back(vec_json(m.row(i)));
  return a;
}

nlohmann::json method_json(const MethodSolution& m) {
  nlohmann::json j{{"method", m.method},
                   {"theta_hat_rad", vec_json(m.theta_rad)},
                   {"theta_hat_arcsec", vec_json(m.theta_rad * kArcsecPerRad)},
                   {"C_EK", mat_json(m.C_EK)},
                   {"covariance_rad2", mat_json(m.covariance_rad2)},
                   {"sigma_arcsec", vec_json(m.sigma_arcsec)},
                   {"chi_square", m.chi_square},
                   {"dof", m.dof},
                   {"converged", m.converged},
                   {"iterations", m.iterations}};
  if (m.error_arcsec) j["error_arcsec"] = vec_json(*m.error_arcsec);
  if (m.error_over_sigma) j["error_over_sigma"] = vec_json(*m.error_over_sigma);
  if (m.tracking) {
    j["tracking"] = {{"rms_arcsec", vec_json(m.tracking->rms_arcsec())},
                     {"mean_nees", m.tracking->nees()},
                     {"estimates", m.tracking->n}};
  }
  nlohmann::json res = nlohmann::json::array();
  for (const auto& o : m.residuals) {
    res.push_back({{"image_id", o.image_id},
                   {"marker_id", o.marker_id},
                   {"t_s", o.t_s},
                   {"residual_um", vec_json(o.um)},
                   {"residual_arcsec", vec_json(o.arcsec)},
                   {"outlier", o.outlier}});
  }
  j["residuals"] = res;
  return j;
}

void print_methods(std::ostream& os, const std::vector<MethodSolution>& ms) {
  os << std::fixed;
  for (const auto& m : ms) {
    const Vec3 th = m.theta_rad * kArcsecPerRad;
    os << "  " << m.method << (m.converged ? "" : " (NOT converged)") << ", " << m.iterations
       << (m.method == "onboard" ? " marker updates" : " iterations") << "\n"
       << std::setprecision(3) << "    theta_hat [arcsec]   " << std::setw(12) << th(0) << std::setw(12) << th(1)
       << std::setw(12) << th(2) << "\n    sigma     [arcsec]   " << std::setw(12) << m.sigma_arcsec(0)
       << std::setw(12) << m.sigma_arcsec(1) << std::setw(12) << m.sigma_arcsec(2) << "\n";
    if (m.error_arcsec) {
      os << "    error     [arcsec]   " << std::setw(12) << (*m.error_arcsec)(0) << std::setw(12)
         << (*m.error_arcsec)(1) << std::setw(12) << (*m.error_arcsec)(2) << "\n    error/sigma          "
         << std::setw(12) << (*m.error_over_sigma)(0) << std::setw(12) << (*m.error_over_sigma)(1) << std::setw(12)
         << (*m.error_over_sigma)(2) << "\n";
    }
    if (m.tracking) {
      const Vec3 rms = m.tracking->rms_arcsec();
      os << "    tracking  [arcsec]   " << std::setw(12) << rms(0) << std::setw(12) << rms(1) << std::setw(12) << rms(2)
         << "   RMS of the error at " << m.tracking->n << " estimates against truth_theta.csv, mean NEES "
         << std::setprecision(2) << m.tracking->nees() << std::setprecision(3) << "\n";
    }
    os << std::setprecision(12) << "    C_EK                 ";
    for (int i = 0; i < 3; ++i) {
      if (i > 0) os << "                         ";
      for (int k = 0; k < 3; ++k) os << std::setw(17) << m.C_EK(i, k);
      os << "\n";
    }
    os << std::scientific << std::setprecision(4) << "    covariance [rad^2]   ";
    for (int i = 0; i < 3; ++i) {
      if (i > 0) os << "                         ";
      for (int k = 0; k < 3; ++k) os << std::setw(13) << m.covariance_rad2(i, k);
      os << "\n";
    }
    os << std::fixed << std::setprecision(2) << "    chi-square " << m.chi_square << " on " << m.dof
       << " degrees of freedom (ratio " << (m.dof > 0 ? m.chi_square / m.dof : 0.0) << ")\n";
  }
  os << std::defaultfloat;
}

}  // namespace

SolveResult solve_dataset(const sim::DataSet& set, const SolveOptions& opt) {
  SolveResult r;
  r.dataset = set.name;
  r.summary = sim::summary(set);
  r.known_markers = !set.v.catalogue.empty();
  r.outlier_k = opt.outlier_k;
  const CalibrationData d = assemble(set.v);
  r.rejected = d.rejected;
  r.all = solve_all(set, d);
  flag_outliers(r, set.noise.image_sigma_m);
  if (r.outliers.empty()) return r;
  const std::set<std::pair<std::uint32_t, std::uint32_t>> drop(r.outliers.begin(), r.outliers.end());
  const sim::DataSet clean = without(set, drop);
  r.without_outliers = solve_all(clean, assemble(clean.v));
  return r;
}

void print_solve(std::ostream& os, const SolveResult& r) {
  os << "data set '" << r.dataset << "': " << r.summary << "\n"
     << (r.known_markers ? "known markers (catalogue)" : "unknown markers (no catalogue)") << "\n";
  for (const auto& [why, n] : r.rejected) os << "  not usable: " << n << " centroid(s), " << why << "\n";
  os << "every observation (" << r.all.front().residuals.size() << " residuals of " << r.all.front().method << "):\n";
  print_methods(os, r.all);
  os << std::setprecision(2) << std::fixed << "outliers: |r - " << r.median_um << " um| > " << r.outlier_k << " x "
     << r.robust_scale_um << " um (1.4826 MAD, floored at the centroid sigma) in x or y: " << r.outliers.size()
     << "\n";
  for (const auto& [image, marker] : r.outliers) os << "  image " << image << " marker " << marker << "\n";
  os << std::defaultfloat;
  if (r.outliers.empty()) return;
  os << "without the outliers:\n";
  print_methods(os, r.without_outliers);
}

void write_solve_json(const std::string& path, const SolveResult& r) {
  nlohmann::json j{{"dataset", r.dataset},
                   {"summary", r.summary},
                   {"known_markers", r.known_markers},
                   {"outlier_test",
                    {{"rule", "|r - median| > k * max(1.4826 MAD, centroid sigma) in x or y, residual components of "
                              "the first method pooled"},
                     {"k", r.outlier_k},
                     {"median_um", r.median_um},
                     {"scale_um", r.robust_scale_um}}}};
  for (const auto& [why, n] : r.rejected) j["not_usable"][why] = n;
  nlohmann::json out = nlohmann::json::array();
  for (const auto& [image, marker] : r.outliers) out.push_back({{"image_id", image}, {"marker_id", marker}});
  j["outliers"] = out;
  for (const auto& m : r.all) j["methods"].push_back(method_json(m));
  for (const auto& m : r.without_outliers) j["methods_without_outliers"].push_back(method_json(m));
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path);
  f << j.dump(2) << "\n";
  if (!f) throw std::runtime_error("write failed: " + path);
}

void write_solve_track(const std::string& csv_path, const std::string& png_path, const SolveResult& r,
                       const sim::DataSet& set) {
  std::vector<std::string> names;
  std::vector<std::vector<TrackedTheta>> tracks;
  for (const MethodSolution& m : r.all) {
    names.push_back(m.method);
    tracks.push_back(scored_track(m, set));
  }
  // The onboard track, and the batch drawn over it (its bars are a fraction of an arcsec).
  std::vector<std::pair<int, std::string>> shown;
  for (const char* method : {"onboard", "lsq_iterated"}) {
    const auto it = std::find(names.begin(), names.end(), method);
    if (it != names.end()) shown.emplace_back(static_cast<int>(it - names.begin()), method);
  }
  write_track_csv(csv_path, names, tracks, truth_at_exposures(set.truth_theta),
                  csv_comments(provenance(sim::ScenarioSource{}), {{"dataset", r.dataset}}));
  if (png_path.empty()) return;
  const double days = std::ceil(set.truth_theta.back().t_s / 86400.0 * 100.0) / 100.0 + 0.01;
  write_tracking_plot(csv_path, png_path, "data set " + r.dataset + ": theta_hat(t) against truth_theta.csv", shown, 0.0,
                      days);
}

void write_solve_plot(const std::string& csv_path, const std::string& png_path, const SolveResult& r) {
  {
    std::ofstream csv(csv_path);
    if (!csv) throw std::runtime_error("cannot write " + csv_path);
    csv << "image_ordinal,image_id,marker_id,t_s,dx_um,dy_um,dx_arcsec,dy_arcsec,outlier\n" << std::setprecision(10);
    std::map<std::uint32_t, int> ordinal;
    for (const auto& o : r.all.front().residuals) ordinal.emplace(o.image_id, static_cast<int>(ordinal.size()) + 1);
    for (const auto& o : r.all.front().residuals) {
      csv << ordinal.at(o.image_id) << ',' << o.image_id << ',' << o.marker_id << ',' << o.t_s << ',' << o.um.x()
          << ',' << o.um.y() << ',' << o.arcsec.x() << ',' << o.arcsec.y() << ',' << (o.outlier ? 1 : 0) << '\n';
    }
  }
  write_residual_plot(csv_path, png_path,
                      "data set " + r.dataset + ": centroid residuals of " + r.all.front().method +
                          " (measured - predicted)");
}

}  // namespace calib::ground
