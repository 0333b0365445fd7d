// The bounds against an independent computation, and the bundle adjustment's
// priors checked by their effect.
//
// The independent bound: the Fisher information of the focal-plane centroids
// themselves. Every sighting's centroid is written here as a function of all
// the parameters - theta, each image's tracker rotation (about E axes) and GPS
// offset, each marker's position offset, the focal-length scale - through the
// pinhole model x = f e_x/e_z, y = f e_y/e_z, and differentiated by central
// finite differences of that whole chain (no Jacobian of the production code,
// no rows of eq. 10, no tangent basis, no Ceres). Then
//   J = G^T G / sigma_reading^2 + diag(prior^-1 of every nuisance),
// and the bound is the theta block of J^-1 (nuisances marginalised). The
// ground's known_marker_bound() and unknown_marker_bound() must agree with it
// to the finite-difference accuracy (~1e-8 relative here; asserted at 1e-6).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <cmath>
#include <map>
#include <vector>

#include "calib/core/rotations.hpp"
#include "calib/ground/bundle_adjustment.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/known_marker_lsq.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

using namespace calib;
using namespace calib::ground;

namespace {

sim::ScenarioConfig scenario(const char* file) {
  return sim::load_scenario(std::string(CALIB_SCENARIO_DIR) + "/" + file);
}

enum class ThetaParam {
  kLeft,      // C_EK = rot_exp(dtheta) C_EK(true): the onboard/batch correction (known markers)
  kAbsolute,  // C_EK = rot_exp(theta) C*_EK: the bundle adjustment's parameter
};

struct FisherSetup {
  const CalibrationData* truth;                // assemble_truth: true attitude, position, centroids
  Mat3 C_EK_true;
  double focal_true;                           // the true focal length, from the variant's truth
  std::map<std::uint32_t, Vec3> positions;     // true positions of the markers used
  double marker_prior_sigma;                   // per axis (known markers: the catalogue's; 0 = exact)
  bool markers_unknown;                        // true: positions free, no prior (bundle adjustment)
  SensorNoise noise;
  ThetaParam theta_param;
};

// Local parameters of one sighting: theta(3), tracker(3), GPS(3), marker(3), focal(1).
using Local = Eigen::Matrix<double, 13, 1>;

Vec2 centroid(const FisherSetup& s, const ImageData& im, const Vec3& r_m, const Local& p) {
  const Vec3 theta = p.segment<3>(0);
  Mat3 C_EK;
  if (s.theta_param == ThetaParam::kLeft) {
    C_EK = rot_exp(theta) * s.C_EK_true;
  } else {
    const Vec3 theta_true = rot_log(s.C_EK_true * s.truth->C_EK_model.transpose());
    C_EK = rot_exp(theta_true + theta) * s.truth->C_EK_model;
  }
  const Mat3 C_JE = im.C_JE * rot_exp(p.segment<3>(3));
  const Vec3 d = (im.R_J + p.segment<3>(6)) - (r_m + p.segment<3>(9));
  const Vec3 e_K = C_EK.transpose() * C_JE.transpose() * d.normalized();
  const double f = s.focal_true * (1.0 + p(12));
  return Vec2(f * e_K.x() / e_K.z(), f * e_K.y() / e_K.z());
}

struct FisherResult {
  Mat3 bound;
  double worst_model_residual_m;  // |model centroid - truth centroid| at zero parameters
};

FisherResult fisher_bound(const FisherSetup& s) {
  // Parameter layout: theta | per image: tracker, GPS | per marker: position | focal.
  std::map<std::uint32_t, int> marker_index;
  std::vector<const ImageData*> images;
  for (const auto& im : s.truth->images) {
    bool used = false;
    for (const auto& sg : im.sightings) {
      if (!s.positions.count(sg.marker_id)) continue;
      marker_index.emplace(sg.marker_id, static_cast<int>(marker_index.size()));
      used = true;
    }
    if (used) images.push_back(&im);
  }
  const int n_img = static_cast<int>(images.size());
  const int n_mk = static_cast<int>(marker_index.size());
  const int n = 3 + 6 * n_img + 3 * n_mk + 1;
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n, n);
  const double w = 1.0 / (s.noise.image_sigma_m * s.noise.image_sigma_m);
  // Steps: 1e-6 rad, 1 m, 1e-6 (truncation ~h^2 relative, rounding ~1e-11).
  Local step;
  step << Vec3::Constant(1e-6), Vec3::Constant(1e-6), Vec3::Constant(1.0), Vec3::Constant(1.0), 1e-6;
  double worst = 0.0;
  for (int i = 0; i < n_img; ++i) {
    const ImageData& im = *images[static_cast<std::size_t>(i)];
    for (const auto& sg : im.sightings) {
      const auto it = s.positions.find(sg.marker_id);
      if (it == s.positions.end()) continue;
      const int m = marker_index.at(sg.marker_id);
      const Vec2 c0 = centroid(s, im, it->second, Local::Zero());
      worst = std::max(worst, (c0 - Vec2(sg.x_m, sg.y_m)).norm());
      Eigen::Matrix<double, 2, 13> G;
      for (int k = 0; k < 13; ++k) {
        Local dp = Local::Zero();
        dp(k) = step(k);
        G.col(k) = (centroid(s, im, it->second, dp) - centroid(s, im, it->second, -dp)) / (2.0 * step(k));
      }
      // Local -> global columns.
      int col[13];
      for (int k = 0; k < 3; ++k) {
        col[k] = k;
        col[3 + k] = 3 + 6 * i + k;
        col[6 + k] = 3 + 6 * i + 3 + k;
        col[9 + k] = 3 + 6 * n_img + 3 * m + k;
      }
      col[12] = n - 1;
      const Eigen::Matrix<double, 13, 13> g = G.transpose() * G * w;
      for (int a = 0; a < 13; ++a)
        for (int b = 0; b < 13; ++b) J(col[a], col[b]) += g(a, b);
    }
  }
  // Priors. A nuisance whose sigma is zero is held fixed: its row and column
  // are replaced by an identity (then it carries no information to theta).
  auto prior = [&](int idx, double sigma) {
    if (sigma > 0.0) {
      J(idx, idx) += 1.0 / (sigma * sigma);
    } else {
      J.row(idx).setZero();
      J.col(idx).setZero();
      J(idx, idx) = 1.0;
    }
  };
  for (int i = 0; i < n_img; ++i) {
    for (int k = 0; k < 3; ++k) {
      prior(3 + 6 * i + k, s.noise.star_tracker_sigma_rad(k));
      prior(3 + 6 * i + 3 + k, s.noise.gps_sigma_m);
    }
  }
  if (!s.markers_unknown) {
    for (int m = 0; m < n_mk; ++m)
      for (int k = 0; k < 3; ++k) prior(3 + 6 * n_img + 3 * m + k, s.marker_prior_sigma);
  }
  prior(n - 1, s.noise.focal_rel_sigma);
  const Eigen::MatrixXd cov = J.ldlt().solve(Eigen::MatrixXd::Identity(n, n));
  return FisherResult{Mat3(cov.topLeftCorner<3, 3>()), worst};
}

std::map<std::uint32_t, Vec3> true_positions(const sim::VariantData& v) {
  std::map<std::uint32_t, Vec3> out;
  for (const auto& m : v.truth.markers) out[m.marker_id] = m.r_J;
  return out;
}

void expect_same_bound(const Mat3& ours, const Mat3& theirs, double rel, const char* what) {
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(theirs(i, i), ours(i, i), rel * ours(i, i)) << what << " axis " << i;
    for (int j = 0; j < 3; ++j) {
      const double scale = std::sqrt(ours(i, i) * ours(j, j));
      EXPECT_NEAR(theirs(i, j), ours(i, j), rel * scale) << what << " (" << i << "," << j << ")";
    }
  }
}

}  // namespace

TEST(Bounds, KnownMarkerBoundIsTheFisherInformationOfTheCentroids) {
  const sim::ScenarioConfig cfg = scenario("table3.toml");
  const sim::Simulator simulator(cfg);
  const SensorNoise noise = sensor_noise(cfg);
  for (std::uint64_t k : {0u, 1u}) {
    const sim::VariantData v = simulator.run_variant(cfg.seed, k);
    const CalibrationData truth = assemble_truth(v);
    FisherSetup s{&truth, v.truth.C_EK, v.truth.focal_length_m, {}, noise.catalogue_sigma_m, false, noise,
                  ThetaParam::kLeft};
    for (const auto& [id, r] : truth.catalogue) s.positions[id] = true_positions(v).at(id);
    ASSERT_GT(noise.catalogue_sigma_m, 0.0);
    ASSERT_GT(noise.focal_rel_sigma, 0.0);
    const FisherResult f = fisher_bound(s);
    // The forward model above reproduces the truth centroids: same frames and camera.
    EXPECT_LT(f.worst_model_residual_m, 1e-12);
    expect_same_bound(f.bound, known_marker_bound(truth, v.truth.C_EK, noise), 1e-6, "known");
  }
}

TEST(Bounds, KnownMarkerBoundCountsEveryNuisance) {
  // Each nuisance alone, so that a dropped or misplaced term cannot hide behind
  // a larger one.
  const sim::ScenarioConfig cfg = scenario("table3.toml");
  const sim::Simulator simulator(cfg);
  const sim::VariantData v = simulator.run_variant(cfg.seed, 2);
  const CalibrationData truth = assemble_truth(v);
  const SensorNoise full = sensor_noise(cfg);
  std::vector<SensorNoise> cases(4);
  for (auto& c : cases) c.image_sigma_m = full.image_sigma_m;
  cases[0].star_tracker_sigma_rad = full.star_tracker_sigma_rad;
  cases[1].gps_sigma_m = full.gps_sigma_m;
  cases[2].catalogue_sigma_m = full.catalogue_sigma_m;
  cases[3].focal_rel_sigma = full.focal_rel_sigma;
  const char* names[] = {"tracker", "gps", "catalogue", "focal"};
  for (std::size_t c = 0; c < cases.size(); ++c) {
    FisherSetup s{&truth, v.truth.C_EK, v.truth.focal_length_m, {}, cases[c].catalogue_sigma_m, false,
                  cases[c], ThetaParam::kLeft};
    for (const auto& [id, r] : truth.catalogue) s.positions[id] = true_positions(v).at(id);
    expect_same_bound(fisher_bound(s).bound, known_marker_bound(truth, v.truth.C_EK, cases[c]), 1e-6, names[c]);
  }
}

TEST(Bounds, UnknownMarkerBoundIsTheFisherInformationOfTheCentroids) {
  const sim::ScenarioConfig cfg = scenario("table1.toml");
  const sim::Simulator simulator(cfg);
  const SensorNoise noise = sensor_noise(cfg);
  const sim::VariantData v = simulator.run_variant(cfg.seed, 3);
  const CalibrationData truth = assemble_truth(v);
  const auto all = true_positions(v);
  FisherSetup s{&truth, v.truth.C_EK, v.truth.focal_length_m, {}, 0.0, true, noise, ThetaParam::kAbsolute};
  for (const std::uint32_t id : v.calibration_marker_ids) s.positions[id] = all.at(id);
  const FisherResult f = fisher_bound(s);
  EXPECT_LT(f.worst_model_residual_m, 1e-12);
  const Mat3 theirs = unknown_marker_bound(truth, v.calibration_marker_ids, all, v.truth.C_EK, noise);
  // ceres::Covariance (sparse QR) of the same information: 1e-6 covers the differences.
  expect_same_bound(f.bound, theirs, 1e-6, "unknown");
}

TEST(Bounds, BundleAdjustmentPriorsActWithTheirStatedSigma) {
  // The priors checked by their effect: with the tracker sigma doubled the
  // estimate moves (by a fraction of its sigma, far above rounding), and each
  // run's covariance is the independent Fisher bound of ITS sigmas (at the
  // truth; the estimate is ~1e-5 rad away, which moves it by well under 2 %).
  const sim::ScenarioConfig cfg = scenario("table1.toml");
  const sim::Simulator simulator(cfg);
  const sim::VariantData v = simulator.run_variant(cfg.seed, 3);
  const CalibrationData d = assemble(v);
  const CalibrationData truth = assemble_truth(v);
  const auto all = true_positions(v);
  const SensorNoise nominal = sensor_noise(cfg);
  SensorNoise doubled = nominal;
  doubled.star_tracker_sigma_rad *= 2.0;

  const BundleAdjustmentResult a = bundle_adjust(d, v.calibration_marker_ids, nominal);
  const BundleAdjustmentResult b = bundle_adjust(d, v.calibration_marker_ids, doubled);
  ASSERT_TRUE(a.converged && b.converged && a.covariance_ok && b.covariance_ok);
  const Vec3 sigma = a.covariance.diagonal().cwiseSqrt();
  EXPECT_GT(((b.theta - a.theta).cwiseQuotient(sigma)).cwiseAbs().maxCoeff(), 1e-3);

  const auto fisher = [&](const SensorNoise& n) {
    FisherSetup s{&truth, v.truth.C_EK, v.truth.focal_length_m, {}, 0.0, true, n, ThetaParam::kAbsolute};
    for (const std::uint32_t id : v.calibration_marker_ids) s.positions[id] = all.at(id);
    return fisher_bound(s).bound;
  };
  const Mat3 fa = fisher(nominal);
  const Mat3 fb = fisher(doubled);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(a.covariance(i, i), fa(i, i), 0.02 * fa(i, i)) << "nominal axis " << i;
    EXPECT_NEAR(b.covariance(i, i), fb(i, i), 0.02 * fb(i, i)) << "doubled axis " << i;
  }
  // The doubled tracker sigma is worth a visibly larger theta1 sigma.
  EXPECT_GT(b.covariance(0, 0), 1.2 * a.covariance(0, 0));
}
