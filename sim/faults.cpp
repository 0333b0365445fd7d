#include "calib/sim/faults.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "calib/sim/config.hpp"
#include "calib/sim/playback.hpp"
#include "calib/sim/random.hpp"
#include "calib/sim/sensor_noise.hpp"

namespace calib::sim {

bool FaultConfig::any() const {
  return centroid_outlier_fraction > 0.0 || misidentified_fraction > 0.0 || tracker_dropout_fraction > 0.0 ||
         tracker_stuck_fraction > 0.0 || gps_outage_fraction > 0.0 || gps_jump_fraction > 0.0 ||
         duplicate_fraction > 0.0 || reorder_fraction > 0.0 || late_fraction > 0.0 || timestamp_jitter_s > 0.0 ||
         nan_fraction > 0.0;
}

namespace {

void require(bool ok, double got, const std::string& key, const std::string& what) {
  if (ok && std::isfinite(got)) return;
  std::ostringstream s;
  s << "faults." << key << ": expected " << what << ", got " << got;
  throw std::invalid_argument(s.str());
}
void fraction(double v, const std::string& key) { require(v >= 0.0 && v <= 1.0, v, key, "0..1"); }
void in_range(double v, double lo_excl, double hi, const std::string& key, const std::string& unit) {
  std::ostringstream what;
  what << lo_excl << " < value <= " << hi << unit;
  require(v > lo_excl && v <= hi, v, key, what.str());
}

}  // namespace

void FaultConfig::validate() const {
  fraction(centroid_outlier_fraction, "centroid_outlier_fraction");
  in_range(centroid_outlier_sigma, 0.0, 1000.0, "centroid_outlier_sigma", "");
  fraction(misidentified_fraction, "misidentified_fraction");
  fraction(tracker_dropout_fraction, "tracker_dropout_fraction");
  in_range(tracker_dropout_s, 0.0, 600.0, "tracker_dropout_s", " s");
  fraction(tracker_stuck_fraction, "tracker_stuck_fraction");
  in_range(tracker_stuck_s, 0.0, 600.0, "tracker_stuck_s", " s");
  fraction(gps_outage_fraction, "gps_outage_fraction");
  in_range(gps_outage_s, 0.0, 600.0, "gps_outage_s", " s");
  fraction(gps_jump_fraction, "gps_jump_fraction");
  in_range(gps_jump_m, 0.0, 1e6, "gps_jump_m", " m");
  fraction(duplicate_fraction, "duplicate_fraction");
  fraction(reorder_fraction, "reorder_fraction");
  fraction(late_fraction, "late_fraction");
  in_range(late_by_s, 0.0, 600.0, "late_by_s", " s");
  require(timestamp_jitter_s >= 0.0 && timestamp_jitter_s <= 1.0, timestamp_jitter_s, "timestamp_jitter_s",
          "0..1 s");
  fraction(nan_fraction, "nan_fraction");
  require(start_s >= 0.0 && start_s <= 1e9, start_s, "start_s", "0..1e9 s");
}

const char* to_string(FaultKind k) {
  switch (k) {
    case FaultKind::kCentroidOutlier: return "centroid_outlier";
    case FaultKind::kMisidentified: return "misidentified";
    case FaultKind::kTrackerDropout: return "tracker_dropout";
    case FaultKind::kTrackerStuck: return "tracker_stuck";
    case FaultKind::kGpsOutage: return "gps_outage";
    case FaultKind::kGpsJump: return "gps_jump";
    case FaultKind::kDuplicate: return "duplicate";
    case FaultKind::kReorder: return "reorder";
    case FaultKind::kLate: return "late";
    case FaultKind::kJitter: return "timestamp_jitter";
    case FaultKind::kNan: return "nan";
    case FaultKind::kCount: break;
  }
  return "unknown";
}

std::size_t FaultLog::count(FaultKind k) const {
  return static_cast<std::size_t>(
      std::count_if(records.begin(), records.end(), [&](const FaultRecord& r) { return r.kind == k; }));
}

std::size_t FaultLog::count(FaultKind k, int input) const {
  return static_cast<std::size_t>(std::count_if(records.begin(), records.end(), [&](const FaultRecord& r) {
    return r.kind == k && r.sample.input == input;
  }));
}

double centroid_sigma_rad(const ScenarioConfig& cfg) {
  const SensorNoise n = sensor_noise(cfg);
  const double tracker2 = 0.5 * (n.star_tracker_sigma_rad(0) * n.star_tracker_sigma_rad(0) +
                                 n.star_tracker_sigma_rad(1) * n.star_tracker_sigma_rad(1));
  const double reading = n.image_sigma_m / cfg.camera.focal_length_m;
  const double h = cfg.orbit.altitude_m;
  const double position2 = (n.gps_sigma_m * n.gps_sigma_m + n.catalogue_sigma_m * n.catalogue_sigma_m) / (h * h);
  return std::sqrt(tracker2 + reading * reading + position2);
}

namespace {

constexpr int kTracker = kInputIndex<StarTrackerSample>;
constexpr int kGps = kInputIndex<GpsFix>;
constexpr int kCentroid = kInputIndex<MarkerCentroid>;

// The variant's root (Simulator::start_variant) hands out eight purpose seeds;
// its ninth output seeds the faults, and each kind has its own stream of it.
constexpr int kSimulatorRootDraws = 8;
Rng fault_stream(const VariantData& v, FaultKind kind) {
  Rng root = Rng::for_variant(v.seed, v.k);
  for (int i = 0; i < kSimulatorRootDraws; ++i) (void)root.next_u64();
  return Rng::for_variant(root.next_u64(), static_cast<std::uint64_t>(kind));
}

SampleId id_of(const StarTrackerSample& s) { return {kTracker, s.t_s, 0, s.tracker_id}; }
SampleId id_of(const GpsFix& g) { return {kGps, g.t_s, 0, 0}; }
SampleId id_of(const MarkerCentroid& c) { return {kCentroid, c.t_exposure_s, c.image_id, c.marker_id}; }

double& stamp(StarTrackerSample& s) { return s.t_s; }
double& stamp(GpsFix& g) { return g.t_s; }
double& stamp(MarkerCentroid& c) { return c.t_exposure_s; }

// The stream a sample is ordered in (InputOrder): its tracker, else the one stream.
int stream_of(const StarTrackerSample& s) { return s.tracker_id; }
int stream_of(const GpsFix&) { return 0; }
int stream_of(const MarkerCentroid&) { return 0; }

void set_nan(StarTrackerSample& s) { s.q_IE.w() = std::numeric_limits<double>::quiet_NaN(); }
void set_nan(GpsFix& g) { g.R_J.x() = std::numeric_limits<double>::quiet_NaN(); }
void set_nan(MarkerCentroid& c) { c.x_m = std::numeric_limits<double>::quiet_NaN(); }

// One uniform per candidate, chosen or not, so a candidate's fate does not
// depend on the others'.
bool pick(Rng& r, double fraction) { return r.uniform() < fraction; }

struct Injector {
  const ScenarioConfig& cfg;
  const FaultConfig& f;
  VariantData& v;
  FaultLog& log;

  void record(FaultKind k, const SampleId& s, double value = 0.0) { log.records.push_back({k, s, value}); }

  void outliers() {
    Rng r = fault_stream(v, FaultKind::kCentroidOutlier);
    const double size_m = f.centroid_outlier_sigma * centroid_sigma_rad(cfg) * cfg.camera.focal_length_m;
    for (MarkerCentroid& c : v.centroids) {
      const bool hit = pick(r, f.centroid_outlier_fraction);
      const double angle = r.uniform(0.0, 2.0 * kPi);
      if (!hit || c.t_exposure_s < f.start_s) continue;
      record(FaultKind::kCentroidOutlier, id_of(c), size_m);
      c.x_m += size_m * std::cos(angle);
      c.y_m += size_m * std::sin(angle);
    }
  }

  // The centroid reported under a catalogued id is the image of another
  // marker of the same image, chosen uniformly among the others reported:
  // the identification took the wrong blob for that marker.
  void misidentified() {
    Rng r = fault_stream(v, FaultKind::kMisidentified);
    std::set<std::uint32_t> catalogued;
    for (const CatalogueEntry& e : v.catalogue) catalogued.insert(e.marker_id);
    const std::vector<MarkerCentroid> as_generated = v.centroids;
    for (MarkerCentroid& c : v.centroids) {
      if (catalogued.count(c.marker_id) == 0) continue;
      const bool hit = pick(r, f.misidentified_fraction);
      const double which = r.uniform();
      if (!hit || c.t_exposure_s < f.start_s) continue;
      std::vector<const MarkerCentroid*> others;
      for (const MarkerCentroid& o : as_generated) {
        if (o.image_id == c.image_id && o.marker_id != c.marker_id) others.push_back(&o);
      }
      if (others.empty()) continue;
      const MarkerCentroid& o =
          *others[std::min(others.size() - 1, static_cast<std::size_t>(which * static_cast<double>(others.size())))];
      record(FaultKind::kMisidentified, id_of(c), o.marker_id);
      c.x_m = o.x_m;
      c.y_m = o.y_m;
    }
  }

  // Per image, with `fraction`: fn(exposure, tracker id) for a tracker chosen uniformly.
  template <class Fn>
  void per_image(FaultKind k, double fraction, Fn&& fn) {
    Rng r = fault_stream(v, k);
    for (const ExposureTruth& e : v.truth.exposures) {
      const bool hit = pick(r, fraction);
      const double which = r.uniform();
      if (!hit || e.t_s < f.start_s) continue;
      const int tracker = std::min(v.n_trackers - 1, static_cast<int>(which * v.n_trackers));
      if (fn(e, static_cast<std::uint8_t>(tracker))) ++log.events[static_cast<std::size_t>(k)];
    }
  }

  // Drops the samples of `samples` that `drop` selects, recording each once.
  template <class S, class Drop>
  bool remove(FaultKind k, std::vector<S>& samples, double image_id, Drop&& drop) {
    const std::size_t before = samples.size();
    std::erase_if(samples, [&](const S& s) {
      if (!drop(s)) return false;
      record(k, id_of(s), image_id);
      return true;
    });
    return samples.size() != before;
  }

  void tracker_stuck() {
    per_image(FaultKind::kTrackerStuck, f.tracker_stuck_fraction, [&](const ExposureTruth& e, std::uint8_t j) {
      const double from = e.t_s - f.tracker_stuck_s, to = e.t_s + f.tracker_stuck_s;
      const StarTrackerSample* held = nullptr;
      for (const StarTrackerSample& s : v.star_tracker) {
        if (s.tracker_id == j && s.t_s <= from) held = &s;
      }
      if (held == nullptr) return false;
      const Quat q = held->q_IE;
      for (StarTrackerSample& s : v.star_tracker) {
        if (s.tracker_id != j || s.t_s <= from || s.t_s > to) continue;
        record(FaultKind::kTrackerStuck, id_of(s), e.image_id);
        s.q_IE = q;
      }
      return true;
    });
  }

  void gps_jumps() {
    Rng r = fault_stream(v, FaultKind::kGpsJump);
    bool previous = false;  // one wild fix at a time: the one after a jump is the task's second refusal
    for (GpsFix& g : v.gps) {
      const bool hit = pick(r, f.gps_jump_fraction);
      const double z = r.uniform(-1.0, 1.0), phi = r.uniform(0.0, 2.0 * kPi);
      const bool jump = hit && !previous && g.t_s >= f.start_s;
      previous = jump;
      if (!jump) continue;
      const double s = std::sqrt(1.0 - z * z);
      record(FaultKind::kGpsJump, id_of(g), f.gps_jump_m);
      g.R_J += f.gps_jump_m * Vec3(s * std::cos(phi), s * std::sin(phi), z);
    }
  }

  void nans() {
    Rng r = fault_stream(v, FaultKind::kNan);
    for_each_input([&]<class S>(std::type_identity<S>) {
      for (S& s : recorded<S>(v)) {
        const bool hit = pick(r, f.nan_fraction);
        if (!hit || stamp(s) < f.start_s) continue;
        record(FaultKind::kNan, id_of(s));
        set_nan(s);
      }
    });
  }

  void dropouts() {
    per_image(FaultKind::kTrackerDropout, f.tracker_dropout_fraction, [&](const ExposureTruth& e, std::uint8_t j) {
      return remove(FaultKind::kTrackerDropout, v.star_tracker, e.image_id, [&](const StarTrackerSample& s) {
        return s.tracker_id == j && std::abs(s.t_s - e.t_s) <= 0.5 * f.tracker_dropout_s;
      });
    });
  }

  void outages() {
    per_image(FaultKind::kGpsOutage, f.gps_outage_fraction, [&](const ExposureTruth& e, std::uint8_t) {
      return remove(FaultKind::kGpsOutage, v.gps, e.image_id,
                    [&](const GpsFix& g) { return std::abs(g.t_s - e.t_s) <= 0.5 * f.gps_outage_s; });
    });
  }

  // Every stamp + N(0, sigma); the centroids of one image share their exposure's error.
  void jitter() {
    Rng r = fault_stream(v, FaultKind::kJitter);
    std::map<std::uint32_t, double> per_image;
    for_each_input([&]<class S>(std::type_identity<S>) {
      for (S& s : recorded<S>(v)) {
        double dt = 0.0;
        if constexpr (std::is_same_v<S, MarkerCentroid>) {
          const auto [it, fresh] = per_image.try_emplace(s.image_id, 0.0);
          if (fresh) it->second = r.normal(f.timestamp_jitter_s);
          dt = it->second;
        } else {
          dt = r.normal(f.timestamp_jitter_s);
        }
        if (stamp(s) < f.start_s) continue;
        record(FaultKind::kJitter, id_of(s), dt);
        stamp(s) += dt;
      }
    });
  }

  void duplicates() {
    Rng r = fault_stream(v, FaultKind::kDuplicate);
    for_each_input([&]<class S>(std::type_identity<S>) {
      std::vector<S>& samples = recorded<S>(v);
      std::vector<S> out;
      out.reserve(samples.size());
      for (const S& s : samples) {
        out.push_back(s);
        const bool hit = pick(r, f.duplicate_fraction);
        if (!hit || InputTraits<S>::time_of(s) < f.start_s) continue;
        record(FaultKind::kDuplicate, id_of(s));
        out.push_back(s);
      }
      samples = std::move(out);
    });
  }

  // Delivery ranks: a sample keeps its index unless moved to just before index `m` (m - 0.5).
  template <class S>
  static void move_by_rank(std::vector<S>& samples, const std::vector<double>& rank) {
    std::vector<std::size_t> order(samples.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return rank[a] < rank[b]; });
    std::vector<S> out;
    out.reserve(samples.size());
    for (const std::size_t i : order) out.push_back(samples[i]);
    samples = std::move(out);
  }

  // A reordered sample is delivered right after the next sample of its stream
  // stamped later, unless that one is reordered too (then neither moves past the other).
  void reorders() {
    Rng r = fault_stream(v, FaultKind::kReorder);
    for_each_input([&]<class S>(std::type_identity<S>) {
      std::vector<S>& samples = recorded<S>(v);
      std::vector<bool> hit(samples.size());
      for (std::size_t i = 0; i < samples.size(); ++i) {
        hit[i] = pick(r, f.reorder_fraction) && stamp(samples[i]) >= f.start_s;
      }
      std::vector<double> rank(samples.size());
      for (std::size_t i = 0; i < samples.size(); ++i) {
        rank[i] = static_cast<double>(i);
        if (!hit[i]) continue;
        std::size_t j = i + 1;
        while (j < samples.size() && !(stream_of(samples[j]) == stream_of(samples[i]) &&
                                       stamp(samples[j]) > stamp(samples[i]))) {
          ++j;
        }
        if (j == samples.size() || hit[j]) continue;
        record(FaultKind::kReorder, id_of(samples[i]));
        rank[i] = static_cast<double>(j) + 0.5;
      }
      move_by_rank(samples, rank);
    });
  }

  // A late sample is delivered after every sample that follows it stamped up to
  // late_by_s after it. One late sample per late_by_s of a stream, so each is
  // overtaken by samples that are on time.
  void lates() {
    Rng r = fault_stream(v, FaultKind::kLate);
    for_each_input([&]<class S>(std::type_identity<S>) {
      std::vector<S>& samples = recorded<S>(v);
      std::vector<double> rank(samples.size());
      std::map<int, double> busy_until;  // per stream
      for (std::size_t i = 0; i < samples.size(); ++i) {
        rank[i] = static_cast<double>(i);
        const bool hit = pick(r, f.late_fraction);
        const double t = stamp(samples[i]);
        const auto busy = busy_until.find(stream_of(samples[i]));
        if (!hit || t < f.start_s || (busy != busy_until.end() && t <= busy->second)) continue;
        std::size_t m = i + 1;
        while (m < samples.size() && stamp(samples[m]) <= t + f.late_by_s) ++m;
        record(FaultKind::kLate, id_of(samples[i]), f.late_by_s);
        rank[i] = static_cast<double>(m) - 0.5;
        busy_until[stream_of(samples[i])] = t + f.late_by_s;
      }
      move_by_rank(samples, rank);
    });
  }
};

}  // namespace

FaultLog apply_faults(const ScenarioConfig& cfg, VariantData& v) {
  FaultLog log;
  const FaultConfig& f = cfg.faults;
  if (!f.any()) return log;
  f.validate();
  Injector in{cfg, f, v, log};
  // Values first, then what is lost, then the stamps, then the delivery order.
  if (f.centroid_outlier_fraction > 0.0) in.outliers();
  if (f.misidentified_fraction > 0.0) in.misidentified();
  if (f.tracker_stuck_fraction > 0.0) in.tracker_stuck();
  if (f.gps_jump_fraction > 0.0) in.gps_jumps();
  if (f.nan_fraction > 0.0) in.nans();
  if (f.tracker_dropout_fraction > 0.0) in.dropouts();
  if (f.gps_outage_fraction > 0.0) in.outages();
  if (f.timestamp_jitter_s > 0.0) in.jitter();
  if (f.duplicate_fraction > 0.0) in.duplicates();
  if (f.reorder_fraction > 0.0) in.reorders();
  if (f.late_fraction > 0.0) in.lates();
  return log;
}

}  // namespace calib::sim
