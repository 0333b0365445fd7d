// The marker-pair angle residual (pair_angle.hpp marker_pair_angle): its
// sensitivities against finite differences, and its derived sigma against a
// Monte Carlo of the residual with the errors drawn from the same noise.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "calib/core/pair_angle.hpp"
#include "calib/sim/random.hpp"
#include "synthetic.hpp"

using namespace calib;

namespace {

// The Table 3 sensor specification (sim/scenarios/table3.toml through
// sim::sensor_noise): reading error U(+-9 um) per coordinate, f* = f (1 +
// N(0, 0.25 %)), GPS 3 m per axis, catalogue 1 m 3-D RMS.
PairAngleNoise table3_noise() { return PairAngleNoise{9e-6 / std::sqrt(3.0), 0.0025, 3.0, 1.0 / std::sqrt(3.0)}; }

struct PairInputs {
  CameraModel camera;
  Vec2 ca, cb;
  Vec3 R, ra, rb;
};

PairInputs pair_of(const synth::SyntheticScene& s, int image, int a, int b) {
  return PairInputs{s.camera, synth::centroid(s, image, a), synth::centroid(s, image, b), s.images[image].R_J,
                    s.markers[a], s.markers[b]};
}

double residual(const PairInputs& p) {
  const Result<MarkerPairAngle> r = marker_pair_angle(p.camera, p.ca, p.cb, p.R, p.ra, p.rb, PairAngleNoise{});
  EXPECT_TRUE(r.ok());
  return r.value.residual_rad;
}

}  // namespace

TEST(PairAngle, ExactDataGiveAZeroResidual) {
  const auto s = synth::make_scene(Vec3::Zero(), 12, 50e3, 5e3, 16);
  for (int i : {0, 6, 11}) {
    const PairInputs p = pair_of(s, i, 0, 15);
    const Result<MarkerPairAngle> r = marker_pair_angle(p.camera, p.ca, p.cb, p.R, p.ra, p.rb, table3_noise());
    ASSERT_TRUE(r.ok());
    EXPECT_GT(r.value.camera_rad, 5e-3);  // ~7 km at ~670 km
    EXPECT_LT(std::abs(r.value.residual_rad), 1e-12);
  }
}

TEST(PairAngle, SensitivitiesMatchFiniteDifferences) {
  const auto s = synth::make_scene(Vec3::Zero(), 12, 50e3, 5e3, 16);
  for (const auto& [i, a, b] : {std::tuple{0, 0, 15}, std::tuple{5, 3, 12}, std::tuple{11, 1, 2}}) {
    const PairInputs p0 = pair_of(s, i, a, b);
    const MarkerPairAngle g = marker_pair_angle(p0.camera, p0.ca, p0.cb, p0.R, p0.ra, p0.rb, table3_noise()).value;
    // Init-captures: clang 14 cannot capture a structured binding.
    const auto check = [&, i = i, a = a, b = b](const char* what, double analytic, auto&& perturb, double h) {
      PairInputs plus = p0, minus = p0;
      perturb(plus, h);
      perturb(minus, -h);
      const double fd = (residual(plus) - residual(minus)) / (2.0 * h);
      EXPECT_NEAR(analytic, fd, 1e-5 * std::abs(fd) + 1e-14) << what << " image " << i << " pair " << a << "-" << b;
    };
    for (int k = 0; k < 2; ++k) {
      check("centroid_a", g.centroid_a(k), [k](PairInputs& p, double h) { p.ca(k) += h; }, 1e-6);
      check("centroid_b", g.centroid_b(k), [k](PairInputs& p, double h) { p.cb(k) += h; }, 1e-6);
    }
    // s = f*/f - 1: the column is f* d/df*.
    check("focal_scale", g.focal_scale, [](PairInputs& p, double h) { p.camera.focal_length_m *= 1.0 + h; }, 1e-5);
    for (int k = 0; k < 3; ++k) {
      check("spacecraft", g.spacecraft(k), [k](PairInputs& p, double h) { p.R(k) += h; }, 1.0);
      check("marker_a", g.marker_a(k), [k](PairInputs& p, double h) { p.ra(k) += h; }, 1.0);
      check("marker_b", g.marker_b(k), [k](PairInputs& p, double h) { p.rb(k) += h; }, 1.0);
    }
  }
}

// The derived sigma is the standard deviation of the residual when the
// errors are drawn as the specification says: the true camera has f, the
// model f* = f (1 + s); the centroids, the GPS position and the catalogue
// positions carry their own errors. 20,000 draws: the sample sigma's own
// relative error is 1/sqrt(2 N) = 0.5 %, the tolerance 3 %.
TEST(PairAngle, DerivedSigmaMatchesAMonteCarloOfTheResidual) {
  const auto s = synth::make_scene(Vec3::Zero(), 12, 50e3, 5e3, 16);
  const PairAngleNoise n = table3_noise();
  sim::Rng rng(20261219);
  for (const auto& [i, a, b] : {std::tuple{0, 0, 15}, std::tuple{6, 4, 11}, std::tuple{11, 0, 1}}) {
    const PairInputs truth = pair_of(s, i, a, b);
    const double sigma = marker_pair_angle(truth.camera, truth.ca, truth.cb, truth.R, truth.ra, truth.rb, n).value.sigma_rad;
    constexpr int kDraws = 20000;
    double sum = 0.0, sum2 = 0.0;
    for (int d = 0; d < kDraws; ++d) {
      PairInputs m = truth;
      m.camera.focal_length_m *= 1.0 + rng.normal(n.focal_rel_sigma);
      for (int k = 0; k < 2; ++k) {
        m.ca(k) += rng.normal(n.image_sigma_m);
        m.cb(k) += rng.normal(n.image_sigma_m);
      }
      for (int k = 0; k < 3; ++k) {
        m.R(k) += rng.normal(n.gps_sigma_m);
        m.ra(k) += rng.normal(n.catalogue_sigma_m);
        m.rb(k) += rng.normal(n.catalogue_sigma_m);
      }
      const double r = residual(m);
      sum += r;
      sum2 += r * r;
    }
    const double mean = sum / kDraws;
    const double sd = std::sqrt(sum2 / kDraws - mean * mean);
    EXPECT_NEAR(sd / sigma, 1.0, 0.03) << "image " << i << " pair " << a << "-" << b << ": sigma " << sigma * kArcsecPerRad
                                      << " arcsec";
    EXPECT_LT(std::abs(mean), 5.0 * sigma / std::sqrt(double{kDraws}));
    PairAngleNoise focal_only{};
    focal_only.focal_rel_sigma = n.focal_rel_sigma;
    const MarkerPairAngle g =
        marker_pair_angle(truth.camera, truth.ca, truth.cb, truth.R, truth.ra, truth.rb, focal_only).value;
    std::printf("[ info ] image %d pair %d-%d: psi %.3f mrad, sigma %.3f arcsec (focal scale alone %.3f), "
                "Monte Carlo %.3f arcsec\n",
                i, a, b, g.camera_rad * 1e3, sigma * kArcsecPerRad, g.sigma_rad * kArcsecPerRad, sd * kArcsecPerRad);
  }
}

TEST(PairAngle, FocalScaleIsTheMainTermAndTheTrackerDoesNotEnter) {
  // For a small field the focal scale moves psi_K by about -psi s.
  const auto s = synth::make_scene(Vec3::Zero(), 12, 50e3, 5e3, 16);
  const PairInputs p = pair_of(s, 6, 0, 15);
  const MarkerPairAngle g = marker_pair_angle(p.camera, p.ca, p.cb, p.R, p.ra, p.rb, table3_noise()).value;
  EXPECT_NEAR(g.focal_scale, -g.camera_rad, 0.01 * g.camera_rad);
  PairAngleNoise focal_only{};
  focal_only.focal_rel_sigma = 0.0025;
  const double sf = marker_pair_angle(p.camera, p.ca, p.cb, p.R, p.ra, p.rb, focal_only).value.sigma_rad;
  EXPECT_GT(sf / g.sigma_rad, 0.95);  // of the total, in quadrature
}

TEST(PairAngle, BadInputIsRefused) {
  const auto s = synth::make_scene(Vec3::Zero(), 12, 50e3, 5e3, 16);
  const PairInputs p = pair_of(s, 6, 0, 15);
  const PairAngleNoise n = table3_noise();
  // Coincident on both sides: nothing to compare.
  EXPECT_EQ(marker_pair_angle(p.camera, p.ca, p.ca, p.R, p.ra, p.ra, n).status, Status::kZeroVector);
  // On one side only: a marker reported at its partner's image (the commonest
  // misidentification), or two catalogue entries at one place, is a disagreement.
  for (const Result<MarkerPairAngle>& r : {marker_pair_angle(p.camera, p.cb, p.cb, p.R, p.ra, p.rb, n),
                                           marker_pair_angle(p.camera, p.ca, p.cb, p.R, p.ra, p.ra, n)}) {
    ASSERT_TRUE(r.ok());
    EXPECT_GT(std::abs(r.value.residual_rad), 5e-3);
    EXPECT_GT(r.value.sigma_rad, 0.0);
    EXPECT_LT(r.value.sigma_rad, 1e-4);  // the focal term of the side that has an angle
    EXPECT_GT(std::abs(r.value.residual_rad) / r.value.sigma_rad, 100.0);
  }
  EXPECT_EQ(marker_pair_angle(p.camera, Vec2(0.2, 0.0), p.cb, p.R, p.ra, p.rb, n).status, Status::kOffFocalPlane);
  EXPECT_EQ(marker_pair_angle(p.camera, p.ca, Vec2(NAN, 0.0), p.R, p.ra, p.rb, n).status, Status::kNonFinite);
  EXPECT_EQ(marker_pair_angle(p.camera, p.ca, p.cb, p.R, p.R, p.rb, n).status, Status::kZeroVector);
  PairAngleNoise bad = n;
  bad.focal_rel_sigma = -1.0;
  EXPECT_EQ(marker_pair_angle(p.camera, p.ca, p.cb, p.R, p.ra, p.rb, bad).status, Status::kBadParameter);
  bad.focal_rel_sigma = INFINITY;
  EXPECT_EQ(marker_pair_angle(p.camera, p.ca, p.cb, p.R, p.ra, p.rb, bad).status, Status::kNonFinite);
  // A noise-free specification: the floor.
  EXPECT_EQ(marker_pair_angle(p.camera, p.ca, p.cb, p.R, p.ra, p.rb, PairAngleNoise{}).value.sigma_rad,
            kPairAngleSigmaFloorRad);
}
