// propagate_sensor_errors (ground/sensor_error_propagation.hpp): which readings
// each source moves, by how much, in which order, and that a linear quantity
// gets its exact variance.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "calib/core/rotations.hpp"
#include "calib/ground/sensor_error_propagation.hpp"

using namespace calib;
using namespace calib::ground;

namespace {

struct ToyCentroid {
  double x_m{0.0};
  double y_m{0.0};
};

struct ToyImage {
  Mat3 C_JE{Mat3::Identity()};
  Vec3 R_J{Vec3::Zero()};
  std::vector<ToyCentroid> centroids;
};

struct ToyInputs {
  std::vector<ToyImage> images;
  double focal_length_m{1.0};
  int moves{0};  // calls of moved()
};

struct ToyAccess {
  static std::size_t images(const ToyInputs& in) { return in.images.size(); }
  static ToyImage& image(ToyInputs& in, std::size_t i) { return in.images[i]; }
  static std::size_t centroids(const ToyInputs& in, std::size_t i) { return in.images[i].centroids.size(); }
  static ToyCentroid& centroid(ToyInputs& in, std::size_t i, std::size_t k) { return in.images[i].centroids[k]; }
  static void scale_focal_length(ToyInputs& in, double factor) { in.focal_length_m *= factor; }
  static void moved(ToyInputs& in, const SensorErrorSource&) { ++in.moves; }
};

ToyInputs two_images() {
  ToyInputs in;
  in.images.resize(2);
  in.images[0].R_J = Vec3(7e6, 1e5, -2e5);
  in.images[0].C_JE = rot_exp(Vec3(0.1, -0.2, 0.3));
  in.images[0].centroids = {{1e-3, -2e-3}, {3e-3, 4e-3}};
  in.images[1].R_J = Vec3(6.9e6, 2e5, -1e5);
  in.images[1].centroids = {{-1e-3, 5e-4}};
  in.focal_length_m = 6.0;
  return in;
}

SensorNoise noise() {
  SensorNoise n;
  n.star_tracker_sigma_rad = Vec3(1e-5, 2e-5, 0.0);  // axis 3 noise-free: skipped
  n.gps_sigma_m = 3.0;
  n.image_sigma_m = 2e-6;
  n.focal_rel_sigma = 0.0025;
  return n;
}

}  // namespace

TEST(SensorErrorPropagation, EverySourceOnceInOrderMovingOnlyItsReading) {
  const ToyInputs nominal = two_images();
  const SensorNoise n = noise();
  using Kind = SensorErrorSource::Kind;
  std::vector<SensorErrorSource> seen;
  propagate_sensor_errors<ToyAccess>(nominal, n, [&](const SensorErrorSource& s, const ToyInputs& p,
                                                     const ToyInputs& m) {
    seen.push_back(s);
    EXPECT_EQ(p.moves, 1);
    EXPECT_EQ(m.moves, 1);
    for (std::size_t i = 0; i < nominal.images.size(); ++i) {
      const bool this_image = s.kind != Kind::kFocalScale && s.image == i;
      const ToyImage& a = nominal.images[i];
      for (const ToyInputs* x : {&p, &m}) {
        const double sign = x == &p ? 1.0 : -1.0;
        const ToyImage& b = x->images[i];
        if (this_image && s.kind == Kind::kStarTracker) {
          // C_JE(true) = C_JE(measured) rot_exp(eps): a rotation about E axis s.axis.
          const Vec3 eps = rot_log(a.C_JE.transpose() * b.C_JE);
          EXPECT_NEAR(eps(s.axis), sign * n.star_tracker_sigma_rad(s.axis), 1e-15);
          EXPECT_NEAR(eps.norm(), n.star_tracker_sigma_rad(s.axis), 1e-15);
        } else {
          EXPECT_EQ(b.C_JE, a.C_JE);
        }
        const Vec3 dR =
            this_image && s.kind == Kind::kGps ? Vec3(sign * n.gps_sigma_m * Vec3::Unit(s.axis)) : Vec3::Zero();
        EXPECT_EQ(b.R_J, a.R_J + dR);
        for (std::size_t k = 0; k < a.centroids.size(); ++k) {
          const bool moved = this_image && s.kind == Kind::kCentroid && s.centroid == k;
          EXPECT_EQ(b.centroids[k].x_m, a.centroids[k].x_m + (moved && s.axis == 0 ? sign * n.image_sigma_m : 0.0));
          EXPECT_EQ(b.centroids[k].y_m, a.centroids[k].y_m + (moved && s.axis == 1 ? sign * n.image_sigma_m : 0.0));
        }
      }
    }
    const double f = s.kind == Kind::kFocalScale ? n.focal_rel_sigma : 0.0;
    EXPECT_EQ(p.focal_length_m, nominal.focal_length_m * (1.0 + f));
    EXPECT_EQ(m.focal_length_m, nominal.focal_length_m * (1.0 - f));
  });
  // Per image: two tracker axes and three GPS axes, interleaved by axis, then
  // x, y of each centroid; the focal scale last.
  const std::vector<std::pair<Kind, int>> image0 = {
      {Kind::kStarTracker, 0}, {Kind::kGps, 0}, {Kind::kStarTracker, 1}, {Kind::kGps, 1}, {Kind::kGps, 2},
      {Kind::kCentroid, 0},    {Kind::kCentroid, 1}, {Kind::kCentroid, 0}, {Kind::kCentroid, 1}};
  ASSERT_EQ(seen.size(), 9u + 7u + 1u);
  for (std::size_t j = 0; j < image0.size(); ++j) {
    EXPECT_EQ(seen[j].kind, image0[j].first) << j;
    EXPECT_EQ(seen[j].axis, image0[j].second) << j;
    EXPECT_EQ(seen[j].image, 0u) << j;
  }
  EXPECT_EQ(seen[5].centroid, 0u);
  EXPECT_EQ(seen[7].centroid, 1u);
  for (std::size_t j = 9; j < 16; ++j) EXPECT_EQ(seen[j].image, 1u) << j;
  EXPECT_EQ(seen.back().kind, Kind::kFocalScale);
}

TEST(SensorErrorPropagation, ALinearQuantityGetsItsExactVariance) {
  // q = 1e-3 R_J(1) of image 1 + 1e3 x of centroid 1 of image 0 + 0.5 f (terms of similar size):
  // var = 1e-6 s_gps^2 + 1e6 s_img^2 + 0.25 (f s_f)^2.
  const ToyInputs nominal = two_images();
  const SensorNoise n = noise();
  const auto q = [](const ToyInputs& in) {
    return 1e-3 * in.images[1].R_J(1) + 1e3 * in.images[0].centroids[1].x_m + 0.5 * in.focal_length_m;
  };
  double var = 0.0;
  propagate_sensor_errors<ToyAccess>(nominal, n, [&](const SensorErrorSource&, const ToyInputs& p, const ToyInputs& m) {
    const double d = 0.5 * (q(p) - q(m));
    var += d * d;
  });
  const double f_sigma = nominal.focal_length_m * n.focal_rel_sigma;
  const double expected =
      1e-6 * n.gps_sigma_m * n.gps_sigma_m + 1e6 * n.image_sigma_m * n.image_sigma_m + 0.25 * f_sigma * f_sigma;
  EXPECT_NEAR(var, expected, 1e-9 * expected);
}
