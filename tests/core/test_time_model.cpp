// The time model of a moving misalignment (calib/core/time_model.hpp).
#include <gtest/gtest.h>

#include <cmath>

#include "calib/core/time_model.hpp"
#include "calib/sim/random.hpp"

using namespace calib;

TEST(TimeModel, JacobianMatchesFiniteDifferences) {
  // theta(t) = J(t) c: the Jacobian by central differences in each of the 18 coefficients.
  sim::Rng rng(7);
  const TimeModel m{5900.0, 1234.0};
  TimeModelCoefficients c;
  for (int k = 0; k < kTimeModelCoefficients; ++k) c(k) = rng.normal(1e-4);
  for (const double t : {0.0, 1234.0, 4000.5, 86400.0 * 2.3}) {
    const TimeModelJacobian J = time_model_jacobian(m, t);
    TimeModelJacobian num;
    const double h = 1e-7;
    for (int k = 0; k < kTimeModelCoefficients; ++k) {
      TimeModelCoefficients cp = c, cm = c;
      cp(k) += h;
      cm(k) -= h;
      num.col(k) = (time_model_theta(m, cp, t) - time_model_theta(m, cm, t)) / (2.0 * h);
    }
    EXPECT_LT((J - num).cwiseAbs().maxCoeff(), 1e-6 * J.cwiseAbs().maxCoeff()) << "t " << t;
    EXPECT_LT((J * c - time_model_theta(m, c, t)).cwiseAbs().maxCoeff(), 1e-12 * c.norm() * (1.0 + std::abs(t)));
  }
}

TEST(TimeModel, AmplitudeAndPhaseAreTheCosineAndSineCoefficients) {
  // A cos(w t' + phi) written with harmonic_coefficients, evaluated by the model.
  const TimeModel m{6000.0, 100.0};
  const Vec3 A(4.0, 3.0, 6.0), phi(0.0, 1.0, 2.0);
  TimeModelCoefficients c = TimeModelCoefficients::Zero();
  Vec3 cc, sc;
  harmonic_coefficients(A, phi, cc, sc);
  c.segment<3>(6) = cc;
  c.segment<3>(9) = sc;
  for (const double t : {100.0, 1700.0, 5000.0}) {
    const double wt = 2.0 * 3.14159265358979323846 * (t - 100.0) / 6000.0;
    const Vec3 expect(A(0) * std::cos(wt + phi(0)), A(1) * std::cos(wt + phi(1)), A(2) * std::cos(wt + phi(2)));
    EXPECT_LT((time_model_theta(m, c, t) - expect).cwiseAbs().maxCoeff(), 1e-13);
  }
  // The second harmonic has twice the frequency, and the rate counts from t_ref.
  c.setZero();
  c(3) = 2.0;     // rate, axis 1
  c(12 + 2) = 1.0; // cos 2wt', axis 3
  const double t = 100.0 + 1500.0;  // a quarter period: cos(2 w t') = cos(pi) = -1
  EXPECT_NEAR(time_model_theta(m, c, t)(0), 3000.0, 1e-9);
  EXPECT_NEAR(time_model_theta(m, c, t)(2), -1.0, 1e-12);
}
