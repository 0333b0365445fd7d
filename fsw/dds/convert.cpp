#include "calib/dds/convert.hpp"

#include <array>
#include <cmath>
#include <cstring>

#include "calib/dds/inputs.hpp"

namespace calib::dds {

static_assert(kMaxTrackers <= calib_msg_MAX_TRACKERS, "TaskHealth.tracker_buffer_fill too small");
static_assert(kMaxCatalogueEntries <= calib_msg_MAX_CATALOGUE, "MarkerCatalogue.entries too small");
static_assert(kTaskRejectReasonCount <= calib_msg_MAX_TASK_REASONS, "InputHealth.rejected too small");
static_assert(kStatusCount <= calib_msg_MAX_CORE_STATUS, "TaskHealth.core_rejected too small");

void mat3_to(const Mat3& m, double* out9) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out9[3 * i + j] = m(i, j);
}

Mat3 mat3_from(const double* in9) {
  Mat3 m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = in9[3 * i + j];
  return m;
}

void vec3_to(const Vec3& v, double* out3) {
  for (int i = 0; i < 3; ++i) out3[i] = v(i);
}

Vec3 vec3_from(const double* in3) { return Vec3(in3[0], in3[1], in3[2]); }

void to_msg(const StarTrackerSample& s, std::uint32_t run_id, std::uint32_t seq, calib_msg_StarTrackerAttitude& m) {
  m.run_id = run_id;
  m.seq = seq;
  m.t = s.t_s;
  m.q[0] = s.q_IE.w();
  m.q[1] = s.q_IE.x();
  m.q[2] = s.q_IE.y();
  m.q[3] = s.q_IE.z();
  m.tracker_id = s.tracker_id;
}

void to_msg(const GpsFix& g, std::uint32_t run_id, std::uint32_t seq, calib_msg_GpsFix& m) {
  m.run_id = run_id;
  m.seq = seq;
  m.t = g.t_s;
  vec3_to(g.R_J, m.R_J);
  vec3_to(g.V_J, m.V_J);
}

void to_msg(const MarkerCentroid& c, calib_msg_MarkerCentroid& m) {
  m.image_id = c.image_id;
  m.marker_id = c.marker_id;
  m.t_exposure = c.t_exposure_s;
  m.x = c.x_m;
  m.y = c.y_m;
}

StarTrackerSample from_msg(const calib_msg_StarTrackerAttitude& m) {
  StarTrackerSample s;
  s.t_s = m.t;
  s.q_IE = Quat(m.q[0], m.q[1], m.q[2], m.q[3]);  // Eigen: (w, x, y, z)
  s.tracker_id = m.tracker_id;
  return s;
}

GpsFix from_msg(const calib_msg_GpsFix& m) {
  GpsFix g;
  g.t_s = m.t;
  g.R_J = vec3_from(m.R_J);
  g.V_J = vec3_from(m.V_J);
  return g;
}

MarkerCentroid from_msg(const calib_msg_MarkerCentroid& m) {
  MarkerCentroid c;
  c.image_id = m.image_id;
  c.marker_id = m.marker_id;
  c.t_exposure_s = m.t_exposure;
  c.x_m = m.x;
  c.y_m = m.y;
  return c;
}

int valid_entries(const calib_msg_CentroidBatch& m) {
  return m.count >= 1 && m.count <= std::uint32_t{calib_msg_MAX_BATCH_CENTROIDS} ? static_cast<int>(m.count) : 0;
}

void to_msg(const RunSetup& s, std::uint32_t run_id, const char* scenario, calib_msg_CalibrationConfig& m) {
  m.run_id = run_id;
  m.focal_length = s.camera.focal_length_m;
  m.half_width_x = s.camera.half_width_x_m;
  m.half_width_y = s.camera.half_width_y_m;
  mat3_to(s.C_EK_model, m.C_EK_model);
  m.epoch_jd_utc = s.eop.epoch_jd_utc;
  m.tai_minus_utc = s.eop.tai_minus_utc_s;
  m.ut1_minus_utc = s.eop.ut1_minus_utc_s;
  m.xp = s.eop.xp_rad;
  m.yp = s.eop.yp_rad;
  m.n_trackers = s.n_trackers > 0 ? static_cast<std::uint32_t>(s.n_trackers) : 0u;
  vec3_to(s.noise.star_tracker_sigma_rad, m.star_tracker_sigma);
  m.gps_sigma = s.noise.gps_sigma_m;
  m.catalogue_sigma = s.noise.catalogue_sigma_m;
  m.image_sigma = s.noise.image_sigma_m;
  m.focal_rel_sigma = s.noise.focal_rel_sigma;
  m.gate_nis = s.onboard.gate_nis;
  vec3_to(s.onboard.theta_random_walk, m.theta_random_walk);
  m.pair_gate = s.onboard.pair_gate;
  m.harmonics = s.onboard.harmonics > 0 ? static_cast<std::uint32_t>(s.onboard.harmonics) : 0u;
  m.harmonic_period = s.onboard.harmonic_period_s;
  m.harmonic_sigma = s.onboard.harmonic_sigma_rad;
  m.theta_rate_sigma = s.onboard.theta_rate_sigma_rad_per_s;
  m.recovery_gated_markers =
      s.onboard.recovery_gated_markers > 0 ? static_cast<std::uint32_t>(s.onboard.recovery_gated_markers) : 0u;
  m.catalogue_count = s.catalogue_count;
  std::memset(m.scenario, 0, sizeof m.scenario);
  if (scenario != nullptr) std::strncpy(m.scenario, scenario, sizeof m.scenario - 1);
}

namespace {
bool all_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

bool same_bits(const double* a, const double* b, std::size_t n) { return std::memcmp(a, b, n * sizeof(double)) == 0; }

// The scalar doubles of a configuration, in IDL order.
constexpr std::size_t kConfigScalars = 17;
std::array<double, kConfigScalars> scalars(const calib_msg_CalibrationConfig& m) {
  return {m.focal_length,    m.half_width_x,    m.half_width_y,     m.epoch_jd_utc, m.tai_minus_utc,
          m.ut1_minus_utc,   m.xp,              m.yp,               m.gps_sigma,    m.catalogue_sigma,
          m.image_sigma,     m.focal_rel_sigma, m.gate_nis,         m.pair_gate,    m.harmonic_period,
          m.harmonic_sigma,  m.theta_rate_sigma};
}

// The field of m outside its physical range (kConfigLimits), or nullptr.
const char* out_of_range(const calib_msg_CalibrationConfig& m) {
  const ConfigLimits& l = kConfigLimits;
  const struct {
    const char* field;
    double v;
    Range r;
  } checks[] = {{"focal_length", m.focal_length, l.focal_length_m},
                {"half_width_x", m.half_width_x, l.half_width_m},
                {"half_width_y", m.half_width_y, l.half_width_m},
                {"epoch_jd_utc", m.epoch_jd_utc, l.epoch_jd_utc},
                {"tai_minus_utc", m.tai_minus_utc, l.tai_minus_utc_s},
                {"ut1_minus_utc", m.ut1_minus_utc, l.ut1_minus_utc_s},
                {"xp", m.xp, l.polar_motion_rad},
                {"yp", m.yp, l.polar_motion_rad},
                {"star_tracker_sigma[0]", m.star_tracker_sigma[0], l.star_tracker_sigma_rad},
                {"star_tracker_sigma[1]", m.star_tracker_sigma[1], l.star_tracker_sigma_rad},
                {"star_tracker_sigma[2]", m.star_tracker_sigma[2], l.star_tracker_sigma_rad},
                {"gps_sigma", m.gps_sigma, l.gps_sigma_m},
                {"catalogue_sigma", m.catalogue_sigma, l.catalogue_sigma_m},
                {"image_sigma", m.image_sigma, l.image_sigma_m},
                {"focal_rel_sigma", m.focal_rel_sigma, l.focal_rel_sigma},
                {"gate_nis", m.gate_nis, l.onboard.gate_nis},
                {"theta_random_walk[0]", m.theta_random_walk[0], l.onboard.theta_random_walk_rad2_per_s},
                {"theta_random_walk[1]", m.theta_random_walk[1], l.onboard.theta_random_walk_rad2_per_s},
                {"theta_random_walk[2]", m.theta_random_walk[2], l.onboard.theta_random_walk_rad2_per_s},
                {"pair_gate", m.pair_gate, l.onboard.pair_gate},
                {"harmonic_period", m.harmonic_period, l.onboard.harmonic_period_s},
                {"harmonic_sigma", m.harmonic_sigma, l.onboard.harmonic_sigma_rad},
                {"theta_rate_sigma", m.theta_rate_sigma, l.onboard.theta_rate_sigma_rad_per_s}};
  for (const auto& c : checks) {
    if (!c.r.contains(c.v)) return c.field;
  }
  // A field of view of at most 90 degrees across each axis.
  if (m.half_width_x > m.focal_length || m.half_width_y > m.focal_length) return "half_width over focal_length";
  if (m.harmonics > static_cast<std::uint32_t>(kMaxMotionHarmonics)) return "harmonics";
  if (m.recovery_gated_markers > static_cast<std::uint32_t>(kMaxGatedMarkers)) return "recovery_gated_markers";
  // With motion states on (MotionModel::on) the period places every marker on the time model.
  const bool motion = (m.harmonics > 0 && m.harmonic_sigma > 0.0) || m.theta_rate_sigma > 0.0;
  if (motion && !(m.harmonic_period >= kMinHarmonicPeriodS)) return "harmonic_period";
  if (m.n_trackers < 1 || m.n_trackers > static_cast<std::uint32_t>(kMaxTrackers)) return "n_trackers";
  if (m.catalogue_count > static_cast<std::uint32_t>(calib_msg_MAX_CATALOGUE)) return "catalogue_count";
  return nullptr;
}
}  // namespace

Status from_msg(const calib_msg_CalibrationConfig& m, RunSetup& out, const char** refused) {
  const std::array<double, kConfigScalars> v = scalars(m);
  if (!all_finite(v.data(), static_cast<int>(v.size())) || !all_finite(m.C_EK_model, 9) ||
      !all_finite(m.star_tracker_sigma, 3) || !all_finite(m.theta_random_walk, 3)) {
    if (refused != nullptr) *refused = "non-finite value";
    return Status::kNonFinite;
  }
  const char* field = out_of_range(m);
  if (field != nullptr) {
    if (refused != nullptr) *refused = field;
    return Status::kBadParameter;
  }
  RunSetup s;
  s.camera.focal_length_m = m.focal_length;
  s.camera.half_width_x_m = m.half_width_x;
  s.camera.half_width_y_m = m.half_width_y;
  s.C_EK_model = mat3_from(m.C_EK_model);
  s.eop.epoch_jd_utc = m.epoch_jd_utc;
  s.eop.tai_minus_utc_s = m.tai_minus_utc;
  s.eop.ut1_minus_utc_s = m.ut1_minus_utc;
  s.eop.xp_rad = m.xp;
  s.eop.yp_rad = m.yp;
  s.n_trackers = static_cast<int>(m.n_trackers);
  s.noise.star_tracker_sigma_rad = vec3_from(m.star_tracker_sigma);
  s.noise.gps_sigma_m = m.gps_sigma;
  s.noise.catalogue_sigma_m = m.catalogue_sigma;
  s.noise.image_sigma_m = m.image_sigma;
  s.noise.focal_rel_sigma = m.focal_rel_sigma;
  s.onboard.gate_nis = m.gate_nis;
  s.onboard.theta_random_walk = vec3_from(m.theta_random_walk);
  s.onboard.pair_gate = m.pair_gate;
  s.onboard.harmonics = static_cast<int>(m.harmonics);
  s.onboard.harmonic_period_s = m.harmonic_period;
  s.onboard.harmonic_sigma_rad = m.harmonic_sigma;
  s.onboard.theta_rate_sigma_rad_per_s = m.theta_rate_sigma;
  s.onboard.recovery_gated_markers = static_cast<int>(m.recovery_gated_markers);
  s.catalogue_count = m.catalogue_count;
  out = s;
  return Status::kOk;
}

bool same_content(const calib_msg_CalibrationConfig& a, const calib_msg_CalibrationConfig& b) {
  const std::array<double, kConfigScalars> va = scalars(a), vb = scalars(b);
  return a.run_id == b.run_id && a.n_trackers == b.n_trackers && a.catalogue_count == b.catalogue_count &&
         a.harmonics == b.harmonics && a.recovery_gated_markers == b.recovery_gated_markers &&
         same_bits(va.data(), vb.data(), va.size()) && same_bits(a.C_EK_model, b.C_EK_model, 9) &&
         same_bits(a.star_tracker_sigma, b.star_tracker_sigma, 3) &&
         same_bits(a.theta_random_walk, b.theta_random_walk, 3) &&
         std::strncmp(a.scenario, b.scenario, sizeof a.scenario) == 0;
}

TaskConfig task_config(const RunSetup& s) {
  return make_task_config(s.noise, s.camera, s.C_EK_model, s.eop, s.n_trackers, s.onboard);
}

Status to_msg(const CatalogueEntry* entries, int n, std::uint32_t run_id, calib_msg_MarkerCatalogue& m) {
  if (n < 0 || n > calib_msg_MAX_CATALOGUE || (entries == nullptr && n > 0)) return Status::kBadParameter;
  std::memset(&m, 0, sizeof m);
  m.run_id = run_id;
  m.count = static_cast<std::uint32_t>(n);
  for (int i = 0; i < n; ++i) {
    m.entries[i].marker_id = entries[i].marker_id;
    vec3_to(entries[i].r_J, m.entries[i].r_J);
  }
  return Status::kOk;
}

int from_msg(const calib_msg_MarkerCatalogue& m, CatalogueEntry* out, int capacity, const char** refused) {
  const char* why = nullptr;
  if (m.count > static_cast<std::uint32_t>(calib_msg_MAX_CATALOGUE) || static_cast<int>(m.count) > capacity ||
      (out == nullptr && m.count > 0)) {
    why = "count";
  }
  const int n = why == nullptr ? static_cast<int>(m.count) : 0;
  for (int i = 0; i < n && why == nullptr; ++i) {
    const Vec3 r = vec3_from(m.entries[i].r_J);
    if (!r.allFinite()) why = "non-finite r_J";
    else if (!kConfigLimits.marker_radius_m.contains(r.norm())) why = "r_J not on the Earth's surface";
  }
  if (why != nullptr) {
    if (refused != nullptr) *refused = why;
    return -1;
  }
  for (int i = 0; i < n; ++i) {
    out[i].marker_id = m.entries[i].marker_id;
    out[i].r_J = vec3_from(m.entries[i].r_J);
  }
  return n;
}

bool same_content(const calib_msg_MarkerCatalogue& a, const calib_msg_MarkerCatalogue& b) {
  if (a.run_id != b.run_id || a.count != b.count) return false;
  const std::uint32_t n = a.count < calib_msg_MAX_CATALOGUE ? a.count : calib_msg_MAX_CATALOGUE;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (a.entries[i].marker_id != b.entries[i].marker_id || !same_bits(a.entries[i].r_J, b.entries[i].r_J, 3)) {
      return false;
    }
  }
  return true;
}

void to_msg(const CalibrationEstimate& e, std::uint32_t run_id, std::uint32_t tick_seq,
            calib_msg_CalibrationEstimate& m) {
  m.run_id = run_id;
  m.seq = e.sequence;
  m.tick_seq = tick_seq;
  m.t = e.t_s;
  m.tick_t = e.tick_s;
  vec3_to(e.theta_hat, m.theta_hat);
  mat3_to(e.C_EK, m.C_EK);
  mat3_to(e.P, m.P);
  m.accepted = e.accepted;
  m.rejected = e.rejected;
  m.markers_processed = e.markers_processed;
}

CalibrationEstimate from_msg(const calib_msg_CalibrationEstimate& m) {
  CalibrationEstimate e;
  e.t_s = m.t;
  e.tick_s = m.tick_t;
  e.theta_hat = vec3_from(m.theta_hat);
  e.C_EK = mat3_from(m.C_EK);
  e.P = mat3_from(m.P);
  e.accepted = m.accepted;
  e.rejected = m.rejected;
  e.markers_processed = m.markers_processed;
  e.sequence = m.seq;
  return e;
}

namespace {
void input_to_msg(const InputCounters& c, calib_msg_InputHealth& m) {
  m.received = c.received;
  m.accepted = c.accepted;
  m.rejected_total = c.rejected_total;
  for (int i = 0; i < calib_msg_MAX_TASK_REASONS; ++i) {
    m.rejected[i] = i < kTaskRejectReasonCount ? c.rejected[static_cast<std::size_t>(i)] : 0u;
  }
}
}  // namespace

void to_msg(const TaskHealth& h, const LinkHealth& link, calib_msg_TaskHealth& m) {
  m.run_id = link.run_id;
  m.seq = link.seq;
  m.task_state = static_cast<std::uint8_t>(h.state);
  m.link_state = static_cast<std::uint8_t>(link.state);
  m.end_of_run = link.end_of_run;
  m.last_tick_seq = link.last_tick_seq;
  m.last_tick_t = h.last_tick_s;
  m.seconds_since_tick = link.seconds_since_tick;
  m.estimate_sequence = link.estimate_sequence;
  m.ticks = h.ticks;
  m.ticks_rejected = h.ticks_rejected;
  m.ticks_incomplete = link.ticks_incomplete;
  for_each_input([&]<class S>(std::type_identity<S>) {
    input_to_msg(InputTraits<S>::counters(h), m.*InputWire<S>::health);
  });
  m.task_reason_count = static_cast<std::uint32_t>(kTaskRejectReasonCount);
  m.centroids_applied = h.centroids_applied;
  m.centroids_pending = h.centroids_pending;
  m.marker_pairs_checked = h.marker_pairs_checked;
  for (int i = 0; i < calib_msg_MAX_CORE_STATUS; ++i) {
    m.core_rejected[i] = i < kStatusCount ? h.core_rejected[static_cast<std::size_t>(i)] : 0u;
  }
  m.core_status_count = static_cast<std::uint32_t>(kStatusCount);
  m.core_unconverged = h.core_unconverged;
  for (int i = 0; i < calib_msg_MAX_TRACKERS; ++i) {
    m.tracker_buffer_fill[i] = i < kMaxTrackers ? h.tracker_buffer_fill[static_cast<std::size_t>(i)] : 0;
  }
  m.gps_buffer_fill = h.gps_buffer_fill;
  m.catalogue_size = h.catalogue_size;
  for (int i = 0; i < calib_msg_MAX_LINK_REASONS; ++i) {
    m.link_rejected[i] = i < kLinkRejectReasonCount ? link.rejected[i] : 0u;
  }
  m.link_reason_count = static_cast<std::uint32_t>(kLinkRejectReasonCount);
  m.input_writers_matched = link.input_writers_matched;
  m.estimate_readers = link.estimate_readers;
  m.checkpoint_load = link.checkpoint_load;
  m.resumed_at_tick = link.resumed_at_tick;
  m.checkpoint_writes = link.checkpoint_writes;
  m.checkpoint_write_errors = link.checkpoint_write_errors;
  m.gated_runs = h.gated_runs;
  m.recoveries = h.recoveries;
  m.recovery_readmitted = h.recovery_readmitted;
  m.recovery_log_overflow = h.recovery_log_overflow;
  m.recovery_abandoned = h.recovery_abandoned;
}

}  // namespace calib::dds
