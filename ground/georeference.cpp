#include "calib/ground/georeference.hpp"

#include <vector>

#include "calib/core/measurement.hpp"

namespace calib::ground {

std::optional<GeoreferenceResult> georeference(const CalibrationData& d, std::uint32_t object_id,
                                               const Mat3& C_EK) {
  std::vector<LineOfSight> lines;
  for (const auto& im : d.images) {
    for (const auto& s : im.sightings) {
      if (s.marker_id != object_id) continue;
      const Vec3 e_E = C_EK * s.e_K;
      lines.push_back(LineOfSight{im.R_J, im.C_JE * e_E, los_jacobian(im.C_JE, e_E)});
    }
  }
  if (lines.size() < 2 || lines.size() > static_cast<std::size_t>(kMaxLinesOfSight)) return std::nullopt;
  const auto r = triangulate(lines.data(), static_cast<int>(lines.size()));
  if (!r.ok()) return std::nullopt;
  return GeoreferenceResult{r.value, static_cast<int>(lines.size())};
}

}  // namespace calib::ground
