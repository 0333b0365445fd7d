#include "calib/ground/unknown_experiment.hpp"

#include <Eigen/Cholesky>
#include <array>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <map>
#include <optional>
#include <ostream>
#include <stdexcept>

#include "calib/core/camera.hpp"
#include "calib/core/rotations.hpp"
#include "calib/core/scoring.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/estimators.hpp"
#include "calib/ground/georeference.hpp"
#include "calib/ground/monte_carlo.hpp"
#include "calib/ground/sensor_error_propagation.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

namespace calib::ground {

namespace {

constexpr std::size_t kUnknownCount = kUnknownMarkerEstimatorCount;

// propagate_sensor_errors' view of georeference()'s inputs: the data's camera
// is the one a moved centroid's line of sight is re-derived with.
struct ReferencingAccess {
  static std::size_t images(const CalibrationData& d) { return d.images.size(); }
  static ImageData& image(CalibrationData& d, std::size_t i) { return d.images[i]; }
  static std::size_t centroids(const CalibrationData& d, std::size_t i) { return d.images[i].sightings.size(); }
  static Sighting& centroid(CalibrationData& d, std::size_t i, std::size_t k) { return d.images[i].sightings[k]; }
  static void scale_focal_length(CalibrationData& d, double factor) { d.camera.focal_length_m *= factor; }
  static void moved(CalibrationData& d, const SensorErrorSource& source) {
    if (source.kind == SensorErrorSource::Kind::kCentroid) {
      Sighting& s = d.images[source.image].sightings[source.centroid];
      s.e_K = line_of_sight(d.camera, s.x_m, s.y_m).value;
    } else if (source.kind == SensorErrorSource::Kind::kFocalScale) {
      for (auto& im : d.images) {
        for (auto& s : im.sightings) {
          const auto e = line_of_sight(d.camera, s.x_m, s.y_m);
          if (e.ok()) s.e_K = e.value;
        }
      }
    }
  }
};

// Covariance of georeference() for each object at the truth, by central
// differences with one-sigma steps: the referencing pass's own errors (star
// tracker and GPS per image, the object's centroids, the focal scale of the
// model camera) and the calibration's theta error with covariance P_theta
// (steps along the columns of its Cholesky factor), all independent.
std::map<std::uint32_t, Mat3> referencing_covariance(const CalibrationData& truth,
                                                     const std::vector<std::uint32_t>& objects,
                                                     const Mat3& C_EK_true, const SensorNoise& n,
                                                     const Mat3& P_theta) {
  std::map<std::uint32_t, Mat3> cov;
  for (const auto o : objects) {
    if (georeference(truth, o, C_EK_true)) cov[o] = Mat3::Zero();
  }
  const auto add = [&](std::uint32_t o, const CalibrationData& p, const CalibrationData& m, const Mat3& Cp,
                       const Mat3& Cm) {
    const auto gp = georeference(p, o, Cp);
    const auto gm = georeference(m, o, Cm);
    if (!gp || !gm) return;
    const Vec3 dr = 0.5 * (gp->r_J - gm->r_J);
    cov[o] += dr * dr.transpose();
  };
  CalibrationData nominal = truth;
  // A detector wide enough that a one-sigma step of an edge centroid is never rejected.
  nominal.camera = CameraModel{truth.camera.focal_length_m, truth.camera.half_width_x_m + 1e-3,
                               truth.camera.half_width_y_m + 1e-3};
  propagate_sensor_errors<ReferencingAccess>(
      nominal, n, [&](const SensorErrorSource& s, const CalibrationData& p, const CalibrationData& m) {
        if (s.kind != SensorErrorSource::Kind::kCentroid) {
          for (const auto& entry : cov) add(entry.first, p, m, C_EK_true, C_EK_true);
          return;
        }
        // Centroid errors are independent per sighting: only its own object moves.
        const std::uint32_t o = truth.images[s.image].sightings[s.centroid].marker_id;
        if (cov.count(o)) add(o, p, m, C_EK_true, C_EK_true);
      });
  const Eigen::LLT<Mat3> llt(P_theta);
  if (llt.info() == Eigen::Success) {
    const Mat3 L = llt.matrixL();
    for (int j = 0; j < 3; ++j) {
      const Mat3 Cp = orthonormalize(rot_exp(L.col(j)) * C_EK_true);
      const Mat3 Cm = orthonormalize(rot_exp(-L.col(j)) * C_EK_true);
      for (const auto& entry : cov) add(entry.first, truth, truth, Cp, Cm);
    }
  }
  return cov;
}

// One unknown-marker variant, a field per row, each estimator at its index in kUnknownMarkerEstimators.
struct UnknownOutcome {
  std::array<Vec3, kUnknownCount> theta_error_arcsec;
  std::array<std::optional<Vec3>, kUnknownCount> claimed_variance_arcsec2;
  std::array<std::optional<SolverStatus>, kUnknownCount> solver;
  Vec3 bound_variance_arcsec2;
  // The referencing pass (if requested): the object, and every marker of its area.
  std::array<std::optional<Vec3>, kUnknownCount> referencing_error_m;
  std::optional<Vec3> referencing_true_alignment_error_m;
  std::optional<Vec3> referencing_bound_variance_m2;
  std::array<std::vector<Vec3>, kUnknownCount> area_error_m;
  std::vector<Vec3> area_bound_variance_m2;
  VariantOutcome record;  // what each estimator reported, for the per-variant CSV
};

// What every variant of one tracker count shares.
struct UnknownRun {
  const sim::Simulator& simulator;
  const SensorNoise& noise;
  const ExperimentOptions& opt;
  const UnknownMarkerOptions& uopt;
  const PaperObserverTuning& observer;
};

// The referencing pass: every marker of the area located with each estimator's
// C_EK and with the true one, and the bound of each.
void georeference_area(const UnknownRun& run, std::uint64_t k, const Mat3& C_EK_true,
                       const std::array<Mat3, kUnknownCount>& C, const Mat3& bound, UnknownOutcome& out) {
  const sim::VariantData ref = run.simulator.run_referencing_pass(run.opt.seed, k);
  const CalibrationData dref = assemble(ref);
  const std::uint32_t object = ref.referencing_object_id;
  std::vector<std::uint32_t> objects;
  std::map<std::uint32_t, Vec3> r_true;
  for (const auto& m : ref.truth.markers) {
    objects.push_back(m.marker_id);
    r_true[m.marker_id] = m.r_J;
  }
  // The referencing pass's own floor: the true alignment.
  if (const auto g = georeference(dref, object, C_EK_true)) {
    out.referencing_true_alignment_error_m = g->r_J - r_true.at(object);
  }
  for (std::size_t i = 0; i < kUnknownCount; ++i) {
    for (const auto o : objects) {
      const auto g = georeference(dref, o, C[i]);
      if (!g) continue;
      const Vec3 err = g->r_J - r_true.at(o);
      if (o == object) {
        out.referencing_error_m[i] = err;
        out.record.methods[i].referencing_error_m = err;
      }
      out.area_error_m[i].push_back(err);
    }
  }
  for (const auto& [o, P] : referencing_covariance(assemble_truth(ref), objects, C_EK_true, run.noise, bound)) {
    if (o == object) out.referencing_bound_variance_m2 = P.diagonal();
    out.area_bound_variance_m2.push_back(P.diagonal());
  }
}

UnknownOutcome unknown_marker_variant(const UnknownRun& run, std::uint64_t k) {
  UnknownOutcome out;
  const sim::VariantData v = run.simulator.run_variant(run.opt.seed, k);
  const CalibrationData d = assemble(v);
  const std::vector<std::uint32_t>& markers = v.calibration_marker_ids;
  const UnknownMarkerVariant in{d, markers, run.noise, run.observer, run.uopt.pairing, run.uopt.ba};
  out.record = variant_record(v);
  std::array<Mat3, kUnknownCount> C;
  for (std::size_t i = 0; i < kUnknownCount; ++i) {
    const EstimatorResult e = kUnknownMarkerEstimators[i].estimate(in);
    C[i] = e.C_EK;
    out.record.methods.push_back(method_outcome(e, v.truth.C_EK));
    out.theta_error_arcsec[i] = out.record.methods.back().error_arcsec;
    if (e.covariance) out.claimed_variance_arcsec2[i] = variance_arcsec2(*e.covariance);
    out.solver[i] = e.solver;
  }
  std::map<std::uint32_t, Vec3> truth_positions;
  for (const auto& m : v.truth.markers) truth_positions[m.marker_id] = m.r_J;
  const Mat3 bound = unknown_marker_bound(assemble_truth(v), markers, truth_positions, v.truth.C_EK, run.noise);
  out.bound_variance_arcsec2 = variance_arcsec2(bound);
  out.record.bound_sigma_arcsec = out.bound_variance_arcsec2.cwiseSqrt();
  if (run.opt.referencing) georeference_area(run, k, v.truth.C_EK, C, bound, out);
  return out;
}

SolverTally solver_tally(const std::vector<UnknownOutcome>& outcomes, std::size_t i, int n_st) {
  SolverTally t{kUnknownMarkerEstimators[i].name, n_st, 0, 0, 0.0};
  double iterations = 0.0;
  std::size_t count = 0;
  for (const auto& o : outcomes) {
    if (!o.solver[i]) continue;
    t.converged += o.solver[i]->converged;
    t.covariance_ok += o.solver[i]->covariance_ok;
    iterations += o.solver[i]->iterations;
    ++count;
  }
  t.mean_iterations = count == 0 ? 0.0 : iterations / static_cast<double>(count);
  return t;
}

void tabulate_calibration(const std::vector<UnknownOutcome>& outcomes, int n_st, UnknownExperimentResult& r) {
  std::vector<TableRow>& rows = r.table.calibration;
  for (std::size_t i = 0; i < kUnknownCount; ++i) {
    rows.push_back(error_row(kUnknownMarkerEstimators[i].name, n_st,
                             column(outcomes, &UnknownOutcome::theta_error_arcsec, i), "arcsec"));
  }
  rows.push_back(variance_row(kBoundRow, n_st, column(outcomes, &UnknownOutcome::bound_variance_arcsec2), "arcsec"));
  for (std::size_t i = 0; i < kUnknownCount; ++i) {
    const UnknownMarkerEstimator& e = kUnknownMarkerEstimators[i];
    if (e.covariance_row != nullptr) {
      rows.push_back(variance_row(e.covariance_row, n_st,
                                  column(outcomes, &UnknownOutcome::claimed_variance_arcsec2, i), "arcsec"));
    }
    if (e.reports_solver) r.solvers.push_back(solver_tally(outcomes, i, n_st));
  }
}

void tabulate_referencing(const std::vector<UnknownOutcome>& outcomes, int n_st, UnknownExperimentResult& r) {
  std::vector<TableRow>& rows = r.table.referencing;
  for (std::size_t i = 0; i < kUnknownCount; ++i) {
    rows.push_back(error_row(kUnknownMarkerEstimators[i].name, n_st,
                             column(outcomes, &UnknownOutcome::referencing_error_m, i), "m"));
  }
  rows.push_back(
      error_row(kTrueAlignmentRow, n_st, column(outcomes, &UnknownOutcome::referencing_true_alignment_error_m), "m"));
  rows.push_back(variance_row(kBoundRow, n_st, column(outcomes, &UnknownOutcome::referencing_bound_variance_m2), "m"));

  // Every marker of the area, pooled over markers and variants.
  for (std::size_t i = 0; i < kUnknownCount; ++i) {
    const std::vector<Vec3> all = column(outcomes, &UnknownOutcome::area_error_m, i);
    Vec3 ms = Vec3::Zero();
    for (const auto& x : all) ms += x.cwiseAbs2();
    if (!all.empty()) ms /= static_cast<double>(all.size());
    const TableRow row = error_row(kUnknownMarkerEstimators[i].name, n_st, all, "m");
    r.area_markers.push_back(row);
    r.area_markers_rms.push_back(TableRow{row.method, n_st, Vec3::Zero(), ms.cwiseSqrt(), row.n, "m"});
  }
  const TableRow bound = variance_row(kBoundRow, n_st, column(outcomes, &UnknownOutcome::area_bound_variance_m2), "m");
  r.area_markers.push_back(bound);
  r.area_markers_rms.push_back(bound);
}

}  // namespace

UnknownExperimentResult run_unknown_marker_experiment(const sim::ScenarioConfig& base, const ExperimentOptions& opt,
                                                      const UnknownMarkerOptions& uopt) {
  if (base.catalogue.enabled) {
    throw std::invalid_argument("scenario '" + base.name + "' has a marker catalogue: not the unknown-marker case");
  }
  const auto t0 = std::chrono::steady_clock::now();
  UnknownExperimentResult result;
  result.table.scenario = base.name;
  result.table.methods = method_names(kUnknownMarkerEstimators);
  for (const int n_st : opt.n_st) {
    sim::ScenarioConfig cfg = base;
    cfg.star_tracker.count = n_st;
    cfg.seed = opt.seed;
    const sim::Simulator simulator(cfg);
    const SensorNoise noise = sensor_noise(cfg);
    PaperObserverTuning observer = uopt.observer;
    observer.prior_sigma_rad = cfg.misalignment.sigma_theta_rad;
    const UnknownRun run{simulator, noise, opt, uopt, observer};
    const auto outcomes = run_monte_carlo(opt.runs, opt.threads,
                                          [&](std::uint64_t k) { return unknown_marker_variant(run, k); },
                                          ProgressOptions{opt.progress, cfg.name + " N_ST=" + std::to_string(n_st)});
    tabulate_calibration(outcomes, n_st, result);
    if (opt.referencing) tabulate_referencing(outcomes, n_st, result);
    append_records(outcomes, result.table.variants);
  }
  result.table.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

void print_area_markers(std::ostream& os, const std::string& title, const UnknownExperimentResult& r) {
  os << title << "\n";
  os << std::left << std::setw(20) << "method" << std::right << std::setw(5) << "N_ST" << std::setw(7) << "n";
  for (const char* c : {"Mx", "My", "Mz", "sx", "sy", "sz", "rms_x", "rms_y", "rms_z"}) os << std::setw(8) << c;
  os << "\n" << std::fixed << std::setprecision(1);
  for (std::size_t i = 0; i < r.area_markers.size(); ++i) {
    const TableRow& a = r.area_markers[i];
    const TableRow& b = r.area_markers_rms[i];
    os << std::left << std::setw(20) << a.method << std::right << std::setw(5) << a.n_st << std::setw(7) << a.n;
    for (int k = 0; k < 3; ++k) os << std::setw(8) << a.mean(k);
    for (int k = 0; k < 3; ++k) os << std::setw(8) << a.std(k);
    for (int k = 0; k < 3; ++k) os << std::setw(8) << b.std(k);
    os << "\n";
  }
  os << std::defaultfloat;
}

}  // namespace calib::ground
