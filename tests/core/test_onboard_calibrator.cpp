#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "calib/core/measurement.hpp"
#include "calib/core/onboard_calibrator.hpp"
#include "calib/core/rotations.hpp"
#include "calib/core/scoring.hpp"
#include "synthetic.hpp"
#include "calib/sim/random.hpp"

using namespace calib;
using calib::synth::make_scene;

namespace {

OnboardConfig config_for(const synth::SyntheticScene& s, double sigma_row_rad, double sigma_prior_rad) {
  OnboardConfig c;
  c.camera = s.camera;
  c.C_EK_model = Mat3::Identity();
  c.P0 = Mat3::Identity() * sigma_prior_rad * sigma_prior_rad;
  c.observer = FuzzyObserverParams{sigma_row_rad * sigma_row_rad, 1.0, Vec3::Zero()};
  return c;
}

Vec3 residual_arcsec(const Mat3& C_true, const Mat3& C_est) {
  return rotation_difference(C_true, C_est) * kArcsecPerRad;
}

// Batch Gauss-Newton on eq. (10), relinearised at each iteration (the test's own solver).
Mat3 batch_solve(const synth::SyntheticScene& s, int iterations) {
  Mat3 C = Mat3::Identity();
  for (int it = 0; it < iterations; ++it) {
    Mat3 N = Mat3::Zero();
    Vec3 b = Vec3::Zero();
    for (size_t i = 0; i < s.images.size(); ++i) {
      for (size_t m = 0; m < s.markers.size(); ++m) {
        const Vec2 p = synth::centroid(s, static_cast<int>(i), static_cast<int>(m));
        const Vec3 e_K = line_of_sight(s.camera, p.x(), p.y()).value;
        const auto rows = known_marker_rows(s.images[i].C_JE, C, e_K, s.images[i].R_J, s.markers[m]).value;
        N += rows.H.transpose() * rows.H;
        b += rows.H.transpose() * rows.z;
      }
    }
    C = orthonormalize(rot_exp(N.ldlt().solve(b)) * C);
  }
  return C;
}

}  // namespace

TEST(OnboardCalibrator, RecoversThetaFromNoiseFreeObservations) {
  for (const double scale : {10.0 * kRadPerArcmin, 1.0 * kRadPerDeg}) {
    const Vec3 theta = Vec3(1.0, -0.7, 1.5) * scale;
    const auto s = make_scene(theta);
    OnboardCalibrator cal;
    ASSERT_EQ(cal.init(config_for(s, 0.01 * kRadPerArcsec, 2.0 * kRadPerDeg)), Status::kOk);
    for (size_t i = 0; i < s.images.size(); ++i)
      for (int m = 0; m < 2; ++m) ASSERT_EQ(cal.update(synth::observation(s, static_cast<int>(i), m)), Status::kOk);
    const Vec3 err = residual_arcsec(s.C_EK_true, cal.C_EK());
    EXPECT_LT(err.cwiseAbs().maxCoeff(), 1e-3) << "scale " << scale << " err " << err.transpose();
    EXPECT_LT((cal.theta_hat() - theta).norm() * kArcsecPerRad, 1e-3);
    EXPECT_EQ(cal.counters().accepted, 24u);
    EXPECT_EQ(cal.counters().rejected_total, 0u);
    EXPECT_EQ(cal.counters().unconverged, 0u);
    // The estimate is an exact rotation.
    EXPECT_LT((cal.C_EK() * cal.C_EK().transpose() - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-15 * 4);
  }
}

TEST(OnboardCalibrator, BatchGaussNewtonRecoversThetaFromNoiseFreeObservations) {
  const Vec3 theta = Vec3(1.0, -0.7, 1.5) * kRadPerDeg;
  const auto s = make_scene(theta);
  EXPECT_LT(residual_arcsec(s.C_EK_true, batch_solve(s, 6)).cwiseAbs().maxCoeff(), 1e-3);
  // Linearised once (the paper's LSQ), the |theta|^2 error at 1 deg is tens of arcsec.
  EXPECT_GT(residual_arcsec(s.C_EK_true, batch_solve(s, 1)).cwiseAbs().maxCoeff(), 1.0);
}

TEST(OnboardCalibrator, IteratingTheMarkerUpdateRemovesTheLinearisationError) {
  const Vec3 theta = Vec3(1.0, -0.7, 1.5) * kRadPerDeg;
  const auto s = make_scene(theta);
  auto run = [&](int iterations) {
    OnboardConfig c = config_for(s, 0.01 * kRadPerArcsec, 2.0 * kRadPerDeg);
    c.max_iterations = iterations;
    OnboardCalibrator cal;
    EXPECT_EQ(cal.init(c), Status::kOk);
    for (size_t i = 0; i < s.images.size(); ++i)
      for (int m = 0; m < 2; ++m) cal.update(synth::observation(s, static_cast<int>(i), m));
    return residual_arcsec(s.C_EK_true, cal.C_EK()).cwiseAbs().maxCoeff();
  };
  const double once = run(1);
  const double iterated = run(6);
  EXPECT_LT(iterated, 1e-3);
  EXPECT_GT(once, 100.0 * iterated);
}

TEST(OnboardCalibrator, CovarianceShrinksAndStaysSymmetric) {
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerArcmin * 10.0);
  OnboardCalibrator cal;
  ASSERT_EQ(cal.init(config_for(s, 5.0 * kRadPerArcsec, kRadPerDeg)), Status::kOk);
  double prev = cal.covariance().trace();
  for (size_t i = 0; i < s.images.size(); ++i) {
    for (int m = 0; m < 2; ++m) ASSERT_EQ(cal.update(synth::observation(s, static_cast<int>(i), m)), Status::kOk);
    const Mat3 P = cal.covariance();
    EXPECT_LE(P.trace(), prev);
    EXPECT_LT((P - P.transpose()).cwiseAbs().maxCoeff(), 1e-18);
    prev = P.trace();
  }
  // theta3 (about the optical axis) is the weakly observable one.
  const Mat3 P = cal.covariance();
  EXPECT_GT(P(2, 2), 10.0 * P(0, 0));
}

TEST(OnboardCalibrator, RejectsBadInputAndLeavesStateUnchanged) {
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerArcmin * 10.0);
  OnboardCalibrator cal;
  EXPECT_EQ(cal.update(synth::observation(s, 0, 0)), Status::kNotInitialised);
  ASSERT_EQ(cal.init(config_for(s, 5.0 * kRadPerArcsec, kRadPerDeg)), Status::kOk);
  ASSERT_EQ(cal.update(synth::observation(s, 0, 0)), Status::kOk);
  const Mat3 C = cal.C_EK();
  const Mat3 P = cal.covariance();

  auto expect_rejected = [&](MarkerObservation o, Status want) {
    EXPECT_EQ(cal.update(o), want);
    EXPECT_EQ(cal.C_EK(), C);
    EXPECT_EQ(cal.covariance(), P);
  };
  MarkerObservation o = synth::observation(s, 1, 0);
  o.x_m = std::nan("");
  expect_rejected(o, Status::kNonFinite);
  o = synth::observation(s, 1, 0);
  o.y_m = -INFINITY;
  expect_rejected(o, Status::kNonFinite);
  o = synth::observation(s, 1, 0);
  o.x_m = 0.2;  // off the 0.1 m half-width detector
  expect_rejected(o, Status::kOffFocalPlane);
  o = synth::observation(s, 1, 0);
  o.r_J = o.R_J;  // marker at the spacecraft
  expect_rejected(o, Status::kZeroVector);
  o = synth::observation(s, 1, 0);
  o.C_JE(0, 0) = std::nan("");
  expect_rejected(o, Status::kNonFinite);
  o = synth::observation(s, 1, 0);
  o.C_JE *= 1.01;  // not a rotation
  expect_rejected(o, Status::kBadParameter);
  EXPECT_EQ(cal.counters().accepted, 1u);
  EXPECT_EQ(cal.counters().rejected_total, 6u);
  EXPECT_EQ(cal.counters().rejected[static_cast<int>(Status::kNonFinite)], 3u);
  EXPECT_EQ(cal.counters().rejected[static_cast<int>(Status::kOffFocalPlane)], 1u);

  // A bad configuration is refused and the calibrator keeps its state.
  OnboardConfig bad = cal.config();
  bad.P0(0, 0) = -1.0;
  EXPECT_EQ(cal.init(bad), Status::kBadParameter);
  bad = cal.config();
  bad.C_EK_model *= 2.0;
  EXPECT_EQ(cal.init(bad), Status::kBadParameter);
  bad = cal.config();
  bad.max_iterations = 0;
  EXPECT_EQ(cal.init(bad), Status::kBadParameter);
  EXPECT_EQ(cal.C_EK(), C);
}

TEST(OnboardCalibrator, InnovationGateRejectsAnOutlier) {
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerArcmin);
  OnboardConfig c = config_for(s, 5.0 * kRadPerArcsec, 20.0 * kRadPerArcmin);
  c.gate_nis = 25.0;
  OnboardCalibrator cal;
  ASSERT_EQ(cal.init(c), Status::kOk);
  for (int i = 0; i < 6; ++i)
    for (int m = 0; m < 2; ++m) ASSERT_EQ(cal.update(synth::observation(s, i, m)), Status::kOk);
  MarkerObservation outlier = synth::observation(s, 6, 0);
  outlier.r_J += Vec3(3000.0, 0.0, 0.0);  // a 3 km catalogue blunder
  const Mat3 C = cal.C_EK();
  EXPECT_EQ(cal.update(outlier), Status::kInnovationGate);
  EXPECT_EQ(cal.C_EK(), C);
  EXPECT_EQ(cal.update(synth::observation(s, 6, 0)), Status::kOk);
}

// The task's recovery (fsw/task/README.md "Recovery"): rebuild() from the
// observations applied live gives the live state bit for bit, and
// innovation_nis() is exactly the quantity the gate compares with gate_nis.
TEST(OnboardCalibrator, RebuildFromTheAppliedObservationsIsBitIdentical) {
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerArcmin, 12, 50e3, 5e3, 16);
  OnboardConfig c = config_for(s, 5.0 * kRadPerArcsec, 20.0 * kRadPerArcmin);
  c.nuisance = NuisanceModel{Vec3(5, 5, 12) * kRadPerArcsec, 3.0, 0.0025, 0.58};
  c.gate_nis = 25.0;
  OnboardCalibrator live;
  ASSERT_EQ(live.init(c), Status::kOk);
  std::vector<MarkerObservation> applied;
  for (int i = 0; i < 4; ++i) {
    for (int m = 0; m < 16; ++m) {
      MarkerObservation o = synth::observation(s, i, m);
      o.image_id = static_cast<std::uint32_t>(100 + i);
      o.marker_id = static_cast<std::uint32_t>(m + 1);
      if (m == 5 && i == 3) o.r_J += Vec3(3000.0, 0.0, 0.0);  // gated: changes nothing
      if (live.update(o) == Status::kOk) applied.push_back(o);
    }
  }
  ASSERT_EQ(live.counters().rejected[static_cast<int>(Status::kInnovationGate)], 1u);
  std::vector<const MarkerObservation*> list;
  for (const MarkerObservation& o : applied) list.push_back(&o);
  OnboardCalibrator rebuilt;
  ASSERT_EQ(rebuilt.init(c), Status::kOk);
  ASSERT_EQ(rebuilt.update(synth::observation(s, 5, 0)), Status::kOk);  // state to be thrown away
  ASSERT_EQ(rebuilt.rebuild(list.data(), static_cast<int>(list.size())), Status::kOk);
  EXPECT_EQ(std::memcmp(rebuilt.C_EK().data(), live.C_EK().data(), sizeof(Mat3)), 0);
  const Mat3 P1 = rebuilt.covariance(), P2 = live.covariance();
  EXPECT_EQ(std::memcmp(P1.data(), P2.data(), sizeof(Mat3)), 0);
  EXPECT_EQ(rebuilt.counters().accepted, 1u);  // the replays are not counted as updates
  EXPECT_EQ(rebuilt.counters().rebuilds, 1u);
  // Without the last one it differs: the list is what is applied.
  list.pop_back();
  ASSERT_EQ(rebuilt.rebuild(list.data(), static_cast<int>(list.size())), Status::kOk);
  EXPECT_NE(std::memcmp(rebuilt.C_EK().data(), live.C_EK().data(), sizeof(Mat3)), 0);
  EXPECT_EQ(rebuilt.rebuild(nullptr, 1), Status::kBadParameter);
  OnboardCalibrator fresh;
  EXPECT_EQ(fresh.rebuild(list.data(), 0), Status::kNotInitialised);
}

TEST(OnboardCalibrator, InnovationNisIsWhatTheGateCompares) {
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerArcmin);
  OnboardConfig c = config_for(s, 5.0 * kRadPerArcsec, 20.0 * kRadPerArcmin);
  OnboardCalibrator cal;
  ASSERT_EQ(cal.init(c), Status::kOk);
  for (int i = 0; i < 6; ++i)
    for (int m = 0; m < 2; ++m) ASSERT_EQ(cal.update(synth::observation(s, i, m)), Status::kOk);
  MarkerObservation o = synth::observation(s, 6, 0);
  o.r_J += Vec3(300.0, 0.0, 0.0);
  double nis = 0.0;
  ASSERT_EQ(cal.innovation_nis(o, nis), Status::kOk);
  ASSERT_GT(nis, 1.0);
  const Mat3 C = cal.C_EK();
  for (const double gate : {std::nextafter(nis, 0.0), nis}) {
    OnboardConfig g = c;
    g.gate_nis = gate;
    OnboardCalibrator gated;
    ASSERT_EQ(gated.init(g), Status::kOk);
    for (int i = 0; i < 6; ++i)
      for (int m = 0; m < 2; ++m) ASSERT_EQ(gated.update(synth::observation(s, i, m)), Status::kOk);
    EXPECT_EQ(gated.update(o), gate < nis ? Status::kInnovationGate : Status::kOk) << gate;
  }
  EXPECT_EQ(cal.C_EK(), C);  // nothing changed
  EXPECT_EQ(cal.counters().accepted, 12u);
  o.R_J(0) = NAN;
  EXPECT_EQ(cal.innovation_nis(o, nis), Status::kNonFinite);
}

// The gate's quantity is the marker's normalised innovation squared: on
// markers whose centroid noise is the filter's row variance it is chi-square
// with 2 degrees of freedom, mean 2 (192 markers: the mean's sigma is 0.14).
// Summed over one row only it would be ~1; without H P H^T in S, larger.
TEST(OnboardCalibrator, InnovationNisOfConsistentMarkersHasTheChiSquareMeanOfTwoDof) {
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerArcmin, 12, 50e3, 5e3, 16);
  const double sigma_rad = 5.0 * kRadPerArcsec;
  OnboardCalibrator cal;
  ASSERT_EQ(cal.init(config_for(s, sigma_rad, 20.0 * kRadPerArcmin)), Status::kOk);
  sim::Rng rng(31);
  double sum = 0.0;
  int n = 0;
  for (size_t i = 0; i < s.images.size(); ++i) {
    for (int m = 0; m < 16; ++m) {
      MarkerObservation o = synth::observation(s, static_cast<int>(i), m);
      o.x_m += rng.normal(sigma_rad * s.camera.focal_length_m);
      o.y_m += rng.normal(sigma_rad * s.camera.focal_length_m);
      double nis = 0.0;
      ASSERT_EQ(cal.innovation_nis(o, nis), Status::kOk);
      sum += nis;
      ++n;
      ASSERT_EQ(cal.update(o), Status::kOk);
    }
  }
  EXPECT_NEAR(sum / n, 2.0, 0.4) << n << " markers";
}

TEST(OnboardCalibrator, RecoversThetaWithNuisanceStates) {
  const Vec3 theta = Vec3(1.0, -0.7, 1.5) * kRadPerDeg;
  const auto s = make_scene(theta, 12, 50e3, 5e3, 16);
  OnboardConfig c = config_for(s, 0.01 * kRadPerArcsec, 2.0 * kRadPerDeg);
  c.nuisance = NuisanceModel{Vec3(5, 5, 12) * kRadPerArcsec, 3.0, 0.0025, 0.58};
  OnboardCalibrator cal;
  ASSERT_EQ(cal.init(c), Status::kOk);
  for (size_t i = 0; i < s.images.size(); ++i) {
    for (int m = 0; m < 16; ++m) {
      MarkerObservation o = synth::observation(s, static_cast<int>(i), m);
      o.image_id = static_cast<std::uint32_t>(100 + i);
      o.marker_id = static_cast<std::uint32_t>(m + 1);
      ASSERT_EQ(cal.update(o), Status::kOk);
    }
  }
  EXPECT_EQ(cal.counters().marker_slots_recycled, 0u);  // 16 markers fit the 16 slots
  // The tracker error per image is common to all of its markers: theta1,2 are
  // known only to ~5 arcsec / sqrt(12 images), whatever the number of markers.
  const Vec3 sigma = sigma_arcsec(cal.covariance());
  // Noise-free data: what is left is the pull of the 2-deg prior, (sigma/prior)^2 theta,
  // a small fraction of the posterior sigma.
  const Vec3 err = residual_arcsec(s.C_EK_true, cal.C_EK());
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(err(i)), 1e-2 * sigma(i)) << i;
  EXPECT_GT(sigma(0), 5.0 / std::sqrt(12.0) * 0.9);
  EXPECT_LT(sigma(0), 5.0 / std::sqrt(12.0) * 1.3);
}

TEST(OnboardCalibrator, InnovationGatePassesAConsistentMarkerAtOneDegree) {
  // The along-line-of-sight part of e_J - e*_J is second order (|z|^2/2 ~ 1.5e-4 at
  // 1 deg): a gate that counted it would refuse every marker of Table 5.
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerDeg);
  OnboardConfig c = config_for(s, 0.2 * kRadPerArcsec, 2.0 * kRadPerDeg);
  c.gate_nis = 13.8;  // chi-square, 2 dof, 99.9 %
  OnboardCalibrator cal;
  ASSERT_EQ(cal.init(c), Status::kOk);
  for (size_t i = 0; i < s.images.size(); ++i)
    for (int m = 0; m < 2; ++m) EXPECT_EQ(cal.update(synth::observation(s, static_cast<int>(i), m)), Status::kOk);
  EXPECT_EQ(cal.counters().rejected_total, 0u);
}

TEST(OnboardCalibrator, ARejectedObservationRenewsNoNuisanceAndTakesNoSlot) {
  // The update renews the image's tracker and GPS states and takes a catalogue
  // slot before the rows are formed; a rejection after that (here the gate)
  // must leave all of it as it was: the run with the outlier equals, bit for
  // bit, the run without it.
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerArcmin, 12, 50e3, 5e3, 16);
  OnboardConfig c = config_for(s, 0.2 * kRadPerArcsec, 20.0 * kRadPerArcmin);
  c.nuisance = NuisanceModel{Vec3(5, 5, 12) * kRadPerArcsec, 3.0, 0.0025, 0.58};
  c.gate_nis = 25.0;
  auto run = [&](bool with_outlier) {
    OnboardCalibrator cal;
    EXPECT_EQ(cal.init(c), Status::kOk);
    for (int i = 0; i < 6; ++i) {
      for (int m = 0; m < 16; ++m) {
        if (with_outlier && i == 3 && m == 4) {
          // Amid image 103, a new image and a 17th marker (the 16 slots are
          // full) with a 3 km catalogue blunder. Had it renewed the image, the
          // tracker and GPS states of image 103 would restart at its next marker;
          // had it taken a slot, marker 1's catalogue state would be dropped.
          MarkerObservation o = synth::observation(s, i, 15);
          o.image_id = 999;
          o.marker_id = 99;
          o.r_J += Vec3(3000.0, 0.0, 0.0);
          EXPECT_EQ(cal.update(o), Status::kInnovationGate);
        }
        MarkerObservation o = synth::observation(s, i, m);
        o.image_id = static_cast<std::uint32_t>(100 + i);
        o.marker_id = static_cast<std::uint32_t>(m + 1);
        EXPECT_EQ(cal.update(o), Status::kOk);
      }
    }
    return cal;
  };
  const OnboardCalibrator plain = run(false);
  const OnboardCalibrator outlier = run(true);
  EXPECT_EQ(outlier.counters().rejected[static_cast<int>(Status::kInnovationGate)], 1u);
  EXPECT_EQ(outlier.counters().accepted, plain.counters().accepted);
  EXPECT_EQ(outlier.counters().marker_slots_recycled, 0u);
  EXPECT_EQ(outlier.C_EK(), plain.C_EK());
  EXPECT_EQ(outlier.covariance(), plain.covariance());
}

TEST(OnboardCalibrator, RandomWalkTimeUpdateIsTheConstantFilterWithTheGrownPrior) {
  // docs/tracking.md: between two markers dt apart the theta covariance grows by
  // theta_random_walk * dt before the update. Reference: a constant-theta
  // calibrator started at the first one's estimate with P0 = P1 + q dt.
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * 10.0 * kRadPerArcmin);
  OnboardConfig c = config_for(s, 2.0 * kRadPerArcsec, 1.0 * kRadPerDeg);
  const Vec3 q = Vec3(1.0, 2.0, 4.0) * 1e-4 * kRadPerArcsec * kRadPerArcsec;  // rad^2/s
  c.theta_random_walk = q;
  OnboardCalibrator rw;
  ASSERT_EQ(rw.init(c), Status::kOk);
  MarkerObservation first = synth::observation(s, 0, 0);
  first.t_s = 100.0;
  ASSERT_EQ(rw.update(first), Status::kOk);
  OnboardConfig constant = c;
  constant.theta_random_walk.setZero();
  OnboardCalibrator once;
  ASSERT_EQ(once.init(constant), Status::kOk);
  ASSERT_EQ(once.update(first), Status::kOk);
  EXPECT_EQ(rw.covariance(), once.covariance());  // no time update before the first marker

  MarkerObservation second = synth::observation(s, 5, 1);
  second.t_s = 100.0 + 3600.0;
  OnboardConfig grown = constant;
  grown.C_EK_model = rw.C_EK();
  grown.P0 = rw.covariance() + Mat3(q.asDiagonal()) * 3600.0;
  OnboardCalibrator ref;
  ASSERT_EQ(ref.init(grown), Status::kOk);
  // A refused observation (NaN time) does not advance the clock.
  MarkerObservation bad = second;
  bad.t_s = NAN;
  EXPECT_EQ(rw.update(bad), Status::kNonFinite);
  ASSERT_EQ(rw.update(second), Status::kOk);
  ASSERT_EQ(ref.update(second), Status::kOk);
  EXPECT_LT((rw.covariance() - ref.covariance()).cwiseAbs().maxCoeff(), 1e-12 * ref.covariance().norm());
  EXPECT_LT(rotation_difference(rw.C_EK(), ref.C_EK()).norm(), 1e-14);
  // The clock moved to the second marker: a third 1800 s later grows P by q 1800.
  MarkerObservation third = synth::observation(s, 9, 0);
  third.t_s = second.t_s + 1800.0;
  OnboardConfig grown3 = constant;
  grown3.C_EK_model = rw.C_EK();
  grown3.P0 = rw.covariance() + Mat3(q.asDiagonal()) * 1800.0;
  OnboardCalibrator ref3;
  ASSERT_EQ(ref3.init(grown3), Status::kOk);
  ASSERT_EQ(rw.update(third), Status::kOk);
  ASSERT_EQ(ref3.update(third), Status::kOk);
  EXPECT_LT((rw.covariance() - ref3.covariance()).cwiseAbs().maxCoeff(), 1e-12 * ref3.covariance().norm());
  // And the grown prior made a difference: the constant filter is tighter.
  ASSERT_EQ(once.update(second), Status::kOk);
  ASSERT_EQ(once.update(third), Status::kOk);
  EXPECT_GT(rw.covariance().trace(), 1.01 * once.covariance().trace());
  // A bad rate is refused at init.
  c.theta_random_walk = Vec3(-1.0, 0.0, 0.0);
  EXPECT_EQ(OnboardCalibrator().init(c), Status::kBadParameter);
}
