#include "calib/ground/unknown_markers.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>

#include "calib/core/camera.hpp"
#include "calib/core/fuzzy_observer.hpp"
#include "calib/core/measurement.hpp"
#include "calib/core/rotations.hpp"
#include "calib/ground/sensor_error_propagation.hpp"

namespace calib::ground {

PairingRule PairingRule::paper(int images_per_pass) {
  if (images_per_pass < 2 || images_per_pass % 2 != 0) {
    throw std::invalid_argument("PairingRule::paper: images_per_pass must be even and >= 2");
  }
  const int n = images_per_pass;
  const int half = n / 2;
  PairingRule r;
  for (int i = 1; i <= half; ++i) {
    r.coplanarity.emplace_back(i, n + 1 - i);
    r.tie_point.push_back({i, i + half, i, n + 1 - i});
  }
  return r;
}

namespace {

// What one image contributes to a row: the sensor readings the row is computed from.
struct ImageInput {
  Mat3 C_JE;
  Vec3 R_J;
  double x_m;
  double y_m;
};

// The same camera with a detector wide enough that a one-sigma perturbation of an
// edge centroid is never rejected (line_of_sight checks the detector bounds).
CameraModel wide(const CameraModel& c, double f) {
  return CameraModel{f, c.half_width_x_m + 1e-3, c.half_width_y_m + 1e-3};
}

bool make_los(const ImageInput& in, const CameraModel& cam, const Mat3& C_EK, LineOfSight& out) {
  const Result<Vec3> e_K = line_of_sight(cam, in.x_m, in.y_m);
  if (!e_K.ok()) return false;
  const Vec3 e_E = C_EK * e_K.value;
  out = LineOfSight{in.R_J, in.C_JE * e_E, los_jacobian(in.C_JE, e_E)};
  return true;
}

// A row over up to four line-of-sight slots, each naming one of the distinct images.
struct RowSpec {
  UnknownRowKind kind;
  std::vector<ImageInput> images;  // distinct images involved
  std::array<int, 4> slot{0, 0, 0, 0};  // (i, j) for (5); (a1, a2, b1, b2) for (4)
  double scale{1.0};
};

// z (1 or 3 components) and h (rows) of one row at C_EK; false if the core rejects it.
bool evaluate(const RowSpec& spec, const CameraModel& cam, const Mat3& C_EK, Eigen::VectorXd& z,
              Eigen::MatrixXd* H) {
  LineOfSight los[4];
  std::vector<LineOfSight> per_image(spec.images.size());
  for (std::size_t k = 0; k < spec.images.size(); ++k) {
    if (!make_los(spec.images[k], cam, C_EK, per_image[k])) return false;
  }
  const int n_slots = spec.kind == UnknownRowKind::kCoplanarity ? 2 : 4;
  for (int s = 0; s < n_slots; ++s) los[s] = per_image[static_cast<std::size_t>(spec.slot[s])];
  if (spec.kind == UnknownRowKind::kCoplanarity) {
    const Result<ScalarRow> r = coplanarity_row(los[0], los[1]);
    if (!r.ok()) return false;
    z.resize(1);
    z(0) = r.value.z / spec.scale;
    if (H) *H = (r.value.h / spec.scale).transpose();
  } else {
    const Result<TiePointRows> r = tie_point_rows(los[0], los[1], los[2], los[3]);
    if (!r.ok()) return false;
    z = r.value.z / spec.scale;
    if (H) *H = r.value.H / spec.scale;
  }
  return true;
}

// A row and the camera it is evaluated with: what the sensor errors move.
struct RowInputs {
  RowSpec spec;
  CameraModel camera;
};

// propagate_sensor_errors' view of a row: each image has one centroid, and the
// lines of sight are derived when the row is evaluated.
struct RowAccess {
  static std::size_t images(const RowInputs& r) { return r.spec.images.size(); }
  static ImageInput& image(RowInputs& r, std::size_t i) { return r.spec.images[i]; }
  static std::size_t centroids(const RowInputs&, std::size_t) { return 1; }
  static ImageInput& centroid(RowInputs& r, std::size_t i, std::size_t) { return r.spec.images[i]; }
  static void scale_focal_length(RowInputs& r, double factor) { r.camera.focal_length_m *= factor; }
  static void moved(RowInputs&, const SensorErrorSource&) {}
};

// Variance of each component of z from the sensor error model.
Eigen::VectorXd propagate_variance(const RowSpec& spec, const CameraModel& model_cam, const Mat3& C_EK,
                                   const SensorNoise& n) {
  const RowInputs nominal{spec, wide(model_cam, model_cam.focal_length_m)};
  Eigen::VectorXd z0;
  if (!evaluate(spec, nominal.camera, C_EK, z0, nullptr)) return Eigen::VectorXd();
  Eigen::VectorXd var = Eigen::VectorXd::Zero(z0.size());
  propagate_sensor_errors<RowAccess>(nominal, n, [&](const SensorErrorSource&, const RowInputs& p, const RowInputs& m) {
    Eigen::VectorXd zp, zm;
    if (!evaluate(p.spec, p.camera, C_EK, zp, nullptr) || !evaluate(m.spec, m.camera, C_EK, zm, nullptr)) return;
    var += (0.5 * (zp - zm)).cwiseAbs2();
  });
  return var;
}

// The images of one area by image number (1-based within the area).
using AreaImages = std::map<int, const ImageData*>;

// The readings of image `number` for `marker`; false if the image or its sighting is missing.
bool image_input(const AreaImages& images, int number, std::uint32_t marker, ImageInput& in) {
  const auto it = images.find(number);
  if (it == images.end()) return false;
  for (const auto& s : it->second->sightings) {
    if (s.marker_id != marker) continue;
    in = ImageInput{it->second->C_JE, it->second->R_J, s.x_m, s.y_m};
    return true;
  }
  return false;
}

// The requested markers seen in this area, in the order given.
std::vector<std::uint32_t> markers_of_area(const AreaImages& images, const std::vector<std::uint32_t>& marker_ids) {
  std::vector<std::uint32_t> markers;
  for (const std::uint32_t m : marker_ids) {
    bool seen = false;
    for (const auto& [number, im] : images) {
      for (const auto& s : im->sightings) seen = seen || s.marker_id == m;
    }
    if (seen) markers.push_back(m);
  }
  return markers;
}

// A row of (5) of images (i, j), normalised by the baseline.
std::optional<RowSpec> coplanarity_spec(const AreaImages& images, std::pair<int, int> pair, std::uint32_t marker) {
  RowSpec spec{UnknownRowKind::kCoplanarity, std::vector<ImageInput>(2), {0, 1, 0, 0}, 1.0};
  if (!image_input(images, pair.first, marker, spec.images[0]) ||
      !image_input(images, pair.second, marker, spec.images[1])) {
    return std::nullopt;
  }
  spec.scale = (spec.images[0].R_J - spec.images[1].R_J).norm();
  return spec;
}

// The rows of (4) of r* from (a1, a2) and r** from (b1, b2), normalised by the
// mean distance of the involved images from the first triangulation.
std::optional<RowSpec> tie_point_spec(const AreaImages& images, const std::array<int, 4>& quad,
                                      std::uint32_t marker, const CameraModel& cam, const Mat3& C_EK) {
  RowSpec spec{UnknownRowKind::kTiePoint, {}, {0, 0, 0, 0}, 1.0};
  std::vector<int> numbers;
  for (std::size_t s = 0; s < 4; ++s) {
    const auto pos = std::find(numbers.begin(), numbers.end(), quad[s]);
    if (pos != numbers.end()) {
      spec.slot[s] = static_cast<int>(pos - numbers.begin());
      continue;
    }
    ImageInput in{};
    if (!image_input(images, quad[s], marker, in)) return std::nullopt;
    spec.slot[s] = static_cast<int>(numbers.size());
    numbers.push_back(quad[s]);
    spec.images.push_back(in);
  }
  LineOfSight a[2];
  if (!make_los(spec.images[static_cast<std::size_t>(spec.slot[0])], cam, C_EK, a[0]) ||
      !make_los(spec.images[static_cast<std::size_t>(spec.slot[1])], cam, C_EK, a[1])) {
    return std::nullopt;
  }
  const Result<Vec3> r_star = triangulate(a, 2);
  if (!r_star.ok()) return std::nullopt;
  double range = 0.0;
  for (const auto& in : spec.images) range += (in.R_J - r_star.value).norm();
  spec.scale = range / static_cast<double>(spec.images.size());
  return spec;
}

// What every row of one area shares.
struct AreaContext {
  int area;
  const CameraModel& cam;        // the wide model camera
  const CameraModel& model_cam;  // the data's model camera
  const Mat3& C_EK;
  const SensorNoise* noise;
};

// Appends the rows of one spec (one or three components); a rejected spec is counted as skipped.
void emit(const std::optional<RowSpec>& spec, std::uint32_t marker, const AreaContext& a, UnknownRowSet& out) {
  Eigen::VectorXd z;
  Eigen::MatrixXd H;
  if (!spec || !evaluate(*spec, a.cam, a.C_EK, z, &H)) {
    ++out.skipped;
    return;
  }
  Eigen::VectorXd var = Eigen::VectorXd::Zero(z.size());
  if (a.noise) {
    var = propagate_variance(*spec, a.model_cam, a.C_EK, *a.noise);
    if (var.size() != z.size()) var = Eigen::VectorXd::Zero(z.size());
  }
  for (Eigen::Index c = 0; c < z.size(); ++c) {
    UnknownMarkerRow r;
    r.kind = spec->kind;
    r.area_index = a.area;
    r.marker_id = marker;
    r.component = static_cast<int>(c);
    r.h = H.row(c).transpose();
    r.z = z(c);
    r.scale_m = spec->scale;
    r.variance = var(c);
    out.rows.push_back(r);
  }
}

}  // namespace

UnknownRowSet unknown_marker_rows(const CalibrationData& d, const std::vector<std::uint32_t>& marker_ids,
                                  const Mat3& C_EK, const PairingRule& rule, const SensorNoise* noise) {
  std::map<int, AreaImages> by_area;
  for (const auto& im : d.images) by_area[im.area_index][static_cast<int>(im.image_id % 100)] = &im;
  const CameraModel cam = wide(d.camera, d.camera.focal_length_m);

  UnknownRowSet out;
  for (const auto& [area, images] : by_area) {
    const AreaContext context{area, cam, d.camera, C_EK, noise};
    const std::vector<std::uint32_t> markers = markers_of_area(images, marker_ids);
    // All (5)/(7) of the area first ...
    for (const std::uint32_t m : markers) {
      for (const auto& pair : rule.coplanarity) emit(coplanarity_spec(images, pair, m), m, context, out);
    }
    // ... then all (4)/(6).
    for (const std::uint32_t m : markers) {
      for (const auto& quad : rule.tie_point) emit(tie_point_spec(images, quad, m, cam, C_EK), m, context, out);
    }
  }
  return out;
}

UnknownMarkerEstimate unknown_lsq_once(const CalibrationData& d, const std::vector<std::uint32_t>& marker_ids,
                                       const PairingRule& rule) {
  const UnknownRowSet set = unknown_marker_rows(d, marker_ids, d.C_EK_model, rule, nullptr);
  if (set.rows.size() < 3) throw std::runtime_error("unknown_lsq_once: fewer than 3 rows");
  Mat3 N = Mat3::Zero();
  Vec3 b = Vec3::Zero();
  for (const auto& r : set.rows) {
    N += r.h * r.h.transpose();
    b += r.h * r.z;
  }
  UnknownMarkerEstimate out;
  out.theta = N.ldlt().solve(b);
  out.C_EK = orthonormalize(rot_exp(out.theta) * d.C_EK_model);
  out.covariance = N.inverse();
  out.rows = set.rows.size();
  return out;
}

// Tuning of the paper's observer, on physical grounds:
//  alpha   the variance of the row's z, propagated from the sensor error model
//          (per row: the star tracker dominates, ~(5"/sqrt(N_ST))^2 for a (5)
//          row); the paper's observer treats rows as independent, so the
//          correlation between rows sharing an image is ignored, as in the paper.
//  beta    = alpha: then z^2 / (beta + h^T P- h) is the normalised innovation
//          squared (about 1 for a consistent filter) and gamma_i = 1 + W_i NIS,
//          so W is dimensionless: dividing a row (z and h) by a constant c and
//          alpha, beta by c^2 leaves K and gamma unchanged, and the paper's W
//          values apply to the normalised rows as given, whatever the paper's
//          (unstated) units of z.
//  P-(0)   the prior of theta, N(0, 10') per axis (method.md section 7).
//  W       the paper's values for (7) and (6), scaled by the schedule in the header.
UnknownMarkerEstimate unknown_paper_observer(const CalibrationData& d, const std::vector<std::uint32_t>& marker_ids,
                                             const SensorNoise& noise, const PaperObserverTuning& t,
                                             const PairingRule& rule) {
  const UnknownRowSet set = unknown_marker_rows(d, marker_ids, d.C_EK_model, rule, &noise);
  FuzzyObserver obs;
  const Status s0 = obs.reset(Vec3::Zero(), Mat3::Identity() * t.prior_sigma_rad * t.prior_sigma_rad);
  if (s0 != Status::kOk) throw std::runtime_error(std::string("paper observer: ") + to_string(s0));
  double c = t.w_reference_rad;  // start at full W
  std::size_t used = 0;
  for (const auto& r : set.rows) {
    const double m = std::clamp(c / t.w_reference_rad, t.w_floor, 1.0);
    const Vec3 W = (r.kind == UnknownRowKind::kCoplanarity ? t.W_coplanarity : t.W_tie_point) * m;
    const double alpha = std::max(r.variance, t.alpha_floor);
    const Vec3 before = obs.theta();
    if (obs.update(r.h, r.z, FuzzyObserverParams{alpha, alpha, W}) != Status::kOk) continue;
    ++used;
    c = (1.0 - t.w_smoothing) * c + t.w_smoothing * (obs.theta() - before).norm();
  }
  UnknownMarkerEstimate out;
  out.theta = obs.theta();
  out.C_EK = orthonormalize(rot_exp(out.theta) * d.C_EK_model);
  out.covariance = obs.theta_covariance();
  out.rows = used;
  return out;
}

}  // namespace calib::ground
