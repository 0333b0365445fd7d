// One onboard update through the installed headers: a marker seen straight
// below the spacecraft with a 10 arcmin misalignment about axis 1 must pull
// theta_hat towards the truth. Exit 0 on success, prints the version.
#include <cstdio>

#include "calib/common/build_info.hpp"
#include "calib/core/camera.hpp"
#include "calib/core/onboard_calibrator.hpp"
#include "calib/core/rotations.hpp"
#include "calib/task/calibration_task.hpp"

int main() {
  using namespace calib;
  const Vec3 theta_true(10.0 * 60.0 * kRadPerArcsec, 0.0, 0.0);
  OnboardConfig cfg;
  cfg.camera.focal_length_m = 6.0;
  cfg.observer.alpha = 1e-12;  // (1 urad)^2 per row: the direction is nearly exact here
  const Mat3 C_JE = Mat3::Identity();  // tracker axes = Earth-fixed axes
  const Vec3 R_J(0.0, 0.0, 7048e3);
  const Vec3 r_J(2e3, 1e3, 6378e3);
  // Truth: e_K = C_EK^T C_JE^T e_J with C_EK = Rot(theta_true).
  const Vec3 e_J = (R_J - r_J).normalized();
  const Vec3 e_K = rot_exp(theta_true).transpose() * C_JE.transpose() * e_J;
  const Result<Vec2> xy = project_to_focal_plane(cfg.camera, e_K);
  OnboardCalibrator cal;
  if (!xy.ok() || cal.init(cfg) != Status::kOk) return 1;
  const MarkerObservation obs{C_JE, R_J, r_J, xy.value(0), xy.value(1), 1, 1};
  if (cal.update(obs) != Status::kOk) return 2;
  const double before = theta_true.norm();
  const double after = (theta_true - cal.theta_hat()).norm();
  std::printf("calib %s (%s): theta error %.1f -> %.1f arcsec, task capacity %d markers\n", version(), git_describe(),
              before * kArcsecPerRad, after * kArcsecPerRad, kMaxCatalogueEntries);
  return after < 0.5 * before ? 0 : 3;
}
