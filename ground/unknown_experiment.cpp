#include "calib/ground/unknown_experiment.hpp"

#include <Eigen/Cholesky>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <map>
#include <ostream>
#include <stdexcept>

#include "calib/core/camera.hpp"
#include "calib/core/rotations.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/georeference.hpp"
#include "calib/ground/monte_carlo.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

namespace calib::ground {

namespace {

constexpr const char* kMethods[] = {"lsq_once", "paper_observer", "bundle_adjustment"};

Vec3 theta_error_arcsec(const Mat3& C_true, const Mat3& C_est) {
  return rotation_difference(C_true, C_est) * kArcsecPerRad;
}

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
  const CameraModel wide{truth.camera.focal_length_m, truth.camera.half_width_x_m + 1e-3,
                         truth.camera.half_width_y_m + 1e-3};
  const auto relos = [](CalibrationData& d, const CameraModel& cam) {
    for (auto& im : d.images) {
      for (auto& s : im.sightings) {
        const auto e = line_of_sight(cam, s.x_m, s.y_m);
        if (e.ok()) s.e_K = e.value;
      }
    }
  };
  const auto add = [&](const CalibrationData& p, const CalibrationData& m, const Mat3& Cp, const Mat3& Cm) {
    for (auto& [o, c] : cov) {
      const auto gp = georeference(p, o, Cp);
      const auto gm = georeference(m, o, Cm);
      if (!gp || !gm) continue;
      const Vec3 dr = 0.5 * (gp->r_J - gm->r_J);
      c += dr * dr.transpose();
    }
  };
  for (std::size_t i = 0; i < truth.images.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      if (n.star_tracker_sigma_rad(a) > 0.0) {
        CalibrationData p = truth, m = truth;
        p.images[i].C_JE = truth.images[i].C_JE * rot_exp(Vec3::Unit(a) * n.star_tracker_sigma_rad(a));
        m.images[i].C_JE = truth.images[i].C_JE * rot_exp(Vec3::Unit(a) * -n.star_tracker_sigma_rad(a));
        add(p, m, C_EK_true, C_EK_true);
      }
      if (n.gps_sigma_m > 0.0) {
        CalibrationData p = truth, m = truth;
        p.images[i].R_J(a) += n.gps_sigma_m;
        m.images[i].R_J(a) -= n.gps_sigma_m;
        add(p, m, C_EK_true, C_EK_true);
      }
    }
    // Centroid errors are independent per sighting: one object at a time.
    if (n.image_sigma_m > 0.0) {
      for (std::size_t k = 0; k < truth.images[i].sightings.size(); ++k) {
        const std::uint32_t o = truth.images[i].sightings[k].marker_id;
        if (!cov.count(o)) continue;
        for (int c = 0; c < 2; ++c) {
          CalibrationData p = truth, m = truth;
          Sighting& sp = p.images[i].sightings[k];
          Sighting& sm = m.images[i].sightings[k];
          (c == 0 ? sp.x_m : sp.y_m) += n.image_sigma_m;
          (c == 0 ? sm.x_m : sm.y_m) -= n.image_sigma_m;
          sp.e_K = line_of_sight(wide, sp.x_m, sp.y_m).value;
          sm.e_K = line_of_sight(wide, sm.x_m, sm.y_m).value;
          const auto gp = georeference(p, o, C_EK_true);
          const auto gm = georeference(m, o, C_EK_true);
          if (!gp || !gm) continue;
          const Vec3 dr = 0.5 * (gp->r_J - gm->r_J);
          cov[o] += dr * dr.transpose();
        }
      }
    }
  }
  if (n.focal_rel_sigma > 0.0) {
    CalibrationData p = truth, m = truth;
    CameraModel cp = wide, cm = wide;
    cp.focal_length_m *= 1.0 + n.focal_rel_sigma;
    cm.focal_length_m *= 1.0 - n.focal_rel_sigma;
    relos(p, cp);
    relos(m, cm);
    add(p, m, C_EK_true, C_EK_true);
  }
  const Eigen::LLT<Mat3> llt(P_theta);
  if (llt.info() == Eigen::Success) {
    const Mat3 L = llt.matrixL();
    for (int j = 0; j < 3; ++j) {
      add(truth, truth, orthonormalize(rot_exp(L.col(j)) * C_EK_true), orthonormalize(rot_exp(-L.col(j)) * C_EK_true));
    }
  }
  return cov;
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
  for (const int n_st : opt.n_st) {
    sim::ScenarioConfig cfg = base;
    cfg.star_tracker.count = n_st;
    cfg.seed = opt.seed;
    const sim::Simulator simulator(cfg);
    const SensorNoise noise = sensor_noise(cfg);
    PaperObserverTuning tuning = uopt.observer;
    tuning.prior_sigma_rad = cfg.misalignment.sigma_theta_rad;

    const auto one_variant = [&](std::uint64_t k) {
      VariantOutcome out;
      const sim::VariantData v = simulator.run_variant(opt.seed, k);
      const CalibrationData d = assemble(v);
      const std::vector<std::uint32_t>& markers = v.calibration_marker_ids;
      std::map<std::string, Mat3> C;
      C["lsq_once"] = unknown_lsq_once(d, markers, uopt.pairing).C_EK;
      C["paper_observer"] = unknown_paper_observer(d, markers, noise, tuning, uopt.pairing).C_EK;
      const BundleAdjustmentResult ba = bundle_adjust(d, markers, noise, uopt.ba);
      C["bundle_adjustment"] = ba.C_EK;
      for (const auto& [name, c] : C) out[name] = theta_error_arcsec(v.truth.C_EK, c);
      out["ba_status"] = Vec3(ba.converged ? 1.0 : 0.0, ba.covariance_ok ? 1.0 : 0.0, ba.iterations);
      if (ba.covariance_ok) out["ba_variance"] = ba.covariance.diagonal() * kArcsecPerRad * kArcsecPerRad;

      std::map<std::uint32_t, Vec3> truth_positions;
      for (const auto& m : v.truth.markers) truth_positions[m.marker_id] = m.r_J;
      const Mat3 bound = unknown_marker_bound(assemble_truth(v), markers, truth_positions, v.truth.C_EK, noise);
      out["bound_variance"] = bound.diagonal() * kArcsecPerRad * kArcsecPerRad;

      if (opt.referencing) {
        const sim::VariantData ref = simulator.run_referencing_pass(opt.seed, k);
        const CalibrationData dref = assemble(ref);
        std::vector<std::uint32_t> objects;
        std::map<std::uint32_t, Vec3> r_true;
        for (const auto& m : ref.truth.markers) {
          objects.push_back(m.marker_id);
          r_true[m.marker_id] = m.r_J;
        }
        // The referencing pass's own floor: the true alignment.
        if (const auto g = georeference(dref, ref.referencing_object_id, v.truth.C_EK)) {
          out["ref:true_C_EK"] = g->r_J - r_true.at(ref.referencing_object_id);
        }
        for (const auto& [name, c] : C) {
          for (const auto o : objects) {
            const auto g = georeference(dref, o, c);
            if (!g) continue;
            const Vec3 err = g->r_J - r_true.at(o);
            if (o == ref.referencing_object_id) out["ref:" + name] = err;
            out["area:" + name + ":" + std::to_string(o)] = err;
          }
        }
        const auto cov = referencing_covariance(assemble_truth(ref), objects, v.truth.C_EK, noise, bound);
        for (const auto& [o, P] : cov) {
          if (o == ref.referencing_object_id) out["ref_bound_variance"] = P.diagonal();
          out["area_bound_variance:" + std::to_string(o)] = P.diagonal();
        }
      }
      return out;
    };

    ProgressOptions progress{opt.progress, cfg.name + " N_ST=" + std::to_string(n_st)};
    const auto outcomes = run_monte_carlo(opt.runs, opt.threads, one_variant, progress);

    for (const char* m : kMethods) {
      const Statistics s = statistics(column(outcomes, m));
      result.table.calibration.push_back(TableRow{m, n_st, s.mean, s.std, s.n, "arcsec"});
    }
    const Statistics b = statistics(column(outcomes, "bound_variance"));
    result.table.calibration.push_back(TableRow{"bound", n_st, Vec3::Zero(), b.mean.cwiseSqrt(), b.n, "arcsec"});
    const Statistics bc = statistics(column(outcomes, "ba_variance"));
    result.table.calibration.push_back(
        TableRow{"ba_covariance", n_st, Vec3::Zero(), bc.mean.cwiseSqrt(), bc.n, "arcsec"});
    const auto status = column(outcomes, "ba_status");
    int conv = 0, cov_ok = 0;
    double iters = 0.0;
    for (const auto& s : status) {
      conv += s(0) > 0.5;
      cov_ok += s(1) > 0.5;
      iters += s(2);
    }
    result.ba_converged.push_back(conv);
    result.ba_covariance_ok.push_back(cov_ok);
    result.ba_mean_iterations.push_back(status.empty() ? 0.0 : iters / static_cast<double>(status.size()));

    if (opt.referencing) {
      for (const char* m : kMethods) {
        const Statistics s = statistics(column(outcomes, std::string("ref:") + m));
        result.table.referencing.push_back(TableRow{m, n_st, s.mean, s.std, s.n, "m"});
      }
      const Statistics rt = statistics(column(outcomes, "ref:true_C_EK"));
      result.table.referencing.push_back(TableRow{"true_C_EK", n_st, rt.mean, rt.std, rt.n, "m"});
      const Statistics rb = statistics(column(outcomes, "ref_bound_variance"));
      result.table.referencing.push_back(TableRow{"bound", n_st, Vec3::Zero(), rb.mean.cwiseSqrt(), rb.n, "m"});

      // Every marker of the area, pooled over markers and variants.
      std::vector<std::string> prefixes;
      for (const char* m : kMethods) prefixes.push_back(std::string("area:") + m + ":");
      prefixes.emplace_back("area_bound_variance:");
      for (std::size_t p = 0; p < prefixes.size(); ++p) {
        std::vector<Vec3> all;
        for (const auto& o : outcomes) {
          for (const auto& [key, val] : o) {
            if (key.rfind(prefixes[p], 0) == 0) all.push_back(val);
          }
        }
        if (p + 1 == prefixes.size()) {
          const Statistics s = statistics(all);
          result.area_markers.push_back(TableRow{"bound", n_st, Vec3::Zero(), s.mean.cwiseSqrt(), s.n, "m"});
          result.area_markers_rms.push_back(TableRow{"bound", n_st, Vec3::Zero(), s.mean.cwiseSqrt(), s.n, "m"});
        } else {
          const Statistics s = statistics(all);
          Vec3 ms = Vec3::Zero();
          for (const auto& x : all) ms += x.cwiseAbs2();
          if (!all.empty()) ms /= static_cast<double>(all.size());
          result.area_markers.push_back(TableRow{kMethods[p], n_st, s.mean, s.std, s.n, "m"});
          result.area_markers_rms.push_back(TableRow{kMethods[p], n_st, Vec3::Zero(), ms.cwiseSqrt(), s.n, "m"});
        }
      }
    }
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
