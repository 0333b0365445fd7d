#pragma once
// The onboard known-marker update (method.md section 3, "the onboard scenario",
// and section 9): one call per marker observation. It forms eq. (11) at the
// current C_EK, processes its three scalar rows with the observer (9), and
// applies the correction as an exact rotation, C_EK <- Rot(dtheta) C_EK.
//
// The one marker's update may be iterated (an iterated-EKF step): relinearise at
// the provisional estimate and re-process the same rows from the same prior
// until the relinearisation point stops moving. That is what makes the filter
// insensitive to 1-deg initial errors (Table 5) without storing any history.
//
// The observer state is the error rotation of the current C_EK (it is reset to
// zero after every applied correction); P is its covariance, which is also the
// covariance of theta_hat to first order.
#include <cstdint>

#include "core/camera.hpp"
#include "core/fuzzy_observer.hpp"
#include "core/status.hpp"
#include "core/types.hpp"

namespace calib {

struct OnboardConfig {
  CameraModel camera{};                     // model camera, f*
  Mat3 C_EK_model{Mat3::Identity()};        // C*_EK, the pre-calibration model
  Mat3 P0{Mat3::Identity() * 1e-4};         // P-(0), rad^2
  FuzzyObserverParams observer{};           // alpha (rad^2 per row), beta, W
  int max_iterations{6};                    // iterations of one marker's update, >= 1
  double iteration_tolerance_rad{1e-11};    // stop when the relinearisation point moves less
  double gate_nis{0.0};                     // reject if the normalised innovation squared exceeds this; 0 = off

  [[nodiscard]] Status validate() const;
};

// One marker seen in one image, with the sensor data interpolated to its exposure.
struct MarkerObservation {
  Mat3 C_JE;      // star tracker attitude in the Earth-fixed frame at the exposure
  Vec3 R_J;       // spacecraft position (GPS), m
  Vec3 r_J;       // catalogue position of the marker, m
  double x_m;     // focal-plane centroid
  double y_m;
};

struct OnboardCounters {
  std::uint32_t accepted{0};
  std::uint32_t rejected_total{0};
  std::uint32_t rejected[kStatusCount]{};   // by Status
  std::uint32_t last_iterations{0};         // iterations used by the last accepted update
  std::uint32_t unconverged{0};             // accepted updates that hit max_iterations
};

class OnboardCalibrator {
 public:
  // Validates the configuration and resets the estimate to C*_EK.
  Status init(const OnboardConfig& config);

  // Processes one marker observation. On any error the estimate, P and the
  // observer are unchanged and the rejection is counted.
  Status update(const MarkerObservation& obs);

  [[nodiscard]] Vec3 theta_hat() const;          // rot_log(C_EK C*_EK^T), rad
  [[nodiscard]] const Mat3& C_EK() const { return C_EK_; }
  [[nodiscard]] Mat3 covariance() const { return observer_.covariance(); }
  [[nodiscard]] const OnboardCounters& counters() const { return counters_; }
  [[nodiscard]] const OnboardConfig& config() const { return config_; }
  [[nodiscard]] bool initialised() const { return initialised_; }

 private:
  Status reject(Status s);

  OnboardConfig config_{};
  Mat3 C_EK_{Mat3::Identity()};
  FuzzyObserver observer_{};
  OnboardCounters counters_{};
  bool initialised_{false};
};

}  // namespace calib
