#include "calib/ground/calibration_data.hpp"

#include <stdexcept>

#include "calib/core/earth_orientation.hpp"
#include "calib/task/interpolation.hpp"

namespace calib::ground {

std::size_t CalibrationData::sighting_count() const {
  std::size_t n = 0;
  for (const auto& im : images) n += im.sightings.size();
  return n;
}

namespace {

// Centroids grouped by image, in the order the simulator emitted them (time, image, marker).
std::map<std::uint32_t, std::vector<const MarkerCentroid*>> by_image(const sim::VariantData& v) {
  std::map<std::uint32_t, std::vector<const MarkerCentroid*>> out;
  for (const auto& c : v.centroids) out[c.image_id].push_back(&c);
  return out;
}

}  // namespace

CalibrationData assemble(const sim::VariantData& v) {
  CalibrationData d;
  d.camera = v.camera_model;
  d.C_EK_model = v.C_EK_model;
  for (const auto& e : v.catalogue) d.catalogue[e.marker_id] = e.r_J;

  // One contiguous span per tracker, as the flight task keeps them.
  std::vector<std::vector<StarTrackerSample>> per_tracker(static_cast<std::size_t>(v.n_trackers));
  for (const auto& s : v.star_tracker) {
    if (s.tracker_id >= per_tracker.size()) throw std::runtime_error("star tracker id out of range");
    per_tracker[s.tracker_id].push_back(s);
  }
  std::vector<TrackerSpan> spans;
  for (const auto& t : per_tracker) spans.push_back(TrackerSpan{t.data(), static_cast<int>(t.size())});
  const InterpolationTolerances tol{};

  std::map<std::uint32_t, int> area_of;
  for (const auto& x : v.truth.exposures) area_of[x.image_id] = x.area_index;

  for (const auto& [image_id, cs] : by_image(v)) {
    ImageData im;
    im.image_id = image_id;
    im.area_index = area_of.count(image_id) ? area_of[image_id] : static_cast<int>(image_id / 100);
    im.t_s = cs.front()->t_exposure_s;
    const auto g = exposure_geometry_at([&](double t) { return itrs_from_gcrs(v.eop, t); }, spans.data(),
                                        static_cast<int>(spans.size()), v.gps.data(),
                                        static_cast<int>(v.gps.size()), im.t_s, tol);
    if (!g.ok()) {
      d.rejected[std::string("image_") + to_string(g.reason)] += cs.size();
      continue;
    }
    im.C_JE = g.value.C_JE;
    im.R_J = g.value.R_J;
    for (const MarkerCentroid* c : cs) {
      const auto e_K = line_of_sight(d.camera, c->x_m, c->y_m);
      if (!e_K.ok()) {
        d.rejected[to_string(e_K.status)] += 1;
        continue;
      }
      im.sightings.push_back(Sighting{c->marker_id, c->x_m, c->y_m, e_K.value});
    }
    d.images.push_back(std::move(im));
  }
  return d;
}

CalibrationData assemble_truth(const sim::VariantData& v) {
  CalibrationData d;
  d.camera = v.camera_model;
  d.camera.focal_length_m = v.truth.focal_length_m;
  d.C_EK_model = v.C_EK_model;
  std::map<std::uint32_t, Vec3> truth_pos;
  for (const auto& m : v.truth.markers) truth_pos[m.marker_id] = m.r_J;
  for (const auto& e : v.catalogue) d.catalogue[e.marker_id] = truth_pos.at(e.marker_id);
  const auto groups = by_image(v);
  for (const auto& x : v.truth.exposures) {
    const auto it = groups.find(x.image_id);
    if (it == groups.end()) continue;
    ImageData im;
    im.image_id = x.image_id;
    im.area_index = x.area_index;
    im.t_s = x.t_s;
    im.C_JE = x.C_JE;
    im.R_J = x.R_J;
    for (const MarkerCentroid* c : it->second) {
      const Vec3 e_K = x.C_JK.transpose() * (x.R_J - truth_pos.at(c->marker_id)).normalized();
      const auto p = project_to_focal_plane(d.camera, e_K);
      if (!p.ok()) continue;
      im.sightings.push_back(Sighting{c->marker_id, p.value.x(), p.value.y(), e_K});
    }
    d.images.push_back(std::move(im));
  }
  return d;
}

}  // namespace calib::ground
