#pragma once
// Errors are values in the flight code: every function that can reject its
// input returns a Status (or a Result carrying one) and leaves its outputs and
// the caller's state untouched when it does.
#include <cstdint>

namespace calib {

enum class Status : std::uint8_t {
  kOk = 0,
  kNonFinite,            // NaN or Inf in an input
  kOffFocalPlane,        // centroid outside the detector
  kZeroVector,           // a direction or position that must be non-zero is (near) zero
  kNonUnitQuaternion,    // attitude quaternion norm outside tolerance
  kSingularGeometry,     // triangulation / normal matrix ill-conditioned
  kBadParameter,         // configuration value out of its domain
  kInnovationGate,       // measurement rejected by the normalised-innovation gate
  kNotInitialised,
  kCount                 // number of codes; keep last
};

inline constexpr int kStatusCount = static_cast<int>(Status::kCount);

constexpr const char* to_string(Status s) {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kNonFinite: return "non_finite";
    case Status::kOffFocalPlane: return "off_focal_plane";
    case Status::kZeroVector: return "zero_vector";
    case Status::kNonUnitQuaternion: return "non_unit_quaternion";
    case Status::kSingularGeometry: return "singular_geometry";
    case Status::kBadParameter: return "bad_parameter";
    case Status::kInnovationGate: return "innovation_gate";
    case Status::kNotInitialised: return "not_initialised";
    case Status::kCount: break;
  }
  return "unknown";
}

// A value with the status of the computation that produced it. `value` is
// meaningful only when ok().
template <class T>
struct Result {
  T value{};
  Status status{Status::kNotInitialised};
  [[nodiscard]] constexpr bool ok() const { return status == Status::kOk; }
  static Result success(const T& v) { return Result{v, Status::kOk}; }
  static Result failure(Status s) { return Result{T{}, s}; }
};

}  // namespace calib
