// Checks shared by the task's tests: a rejection count by reason, and the
// estimate proper (theta, C_EK, P) compared bit for bit.
#pragma once

#include <cstdint>
#include <cstring>

#include "calib/core/types.hpp"
#include "calib/task/calibration_task.hpp"

namespace calib::test {

inline std::uint32_t count(const InputCounters& c, TaskRejectReason r) { return c.rejected[static_cast<int>(r)]; }

inline bool same_state(const CalibrationEstimate& a, const CalibrationEstimate& b) {
  return std::memcmp(a.theta_hat.data(), b.theta_hat.data(), sizeof(Vec3)) == 0 &&
         std::memcmp(a.C_EK.data(), b.C_EK.data(), sizeof(Mat3)) == 0 &&
         std::memcmp(a.P.data(), b.P.data(), sizeof(Mat3)) == 0;
}

}  // namespace calib::test
