#include "calib/ground/dds/recorder_run.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <type_traits>

#include "calib/dds/convert.hpp"
#include "calib/dds/inputs.hpp"
#include "calib/dds/topics.hpp"
#include "calib/sim/playback.hpp"
#include "calib/task/calibration_task.hpp"
#include "calib/task/input_channels.hpp"

namespace calib::ground {

namespace fs = std::filesystem;

const char* to_string(NotWritten r) {
  switch (r) {
    case NotWritten::kOtherRun: return "other_run";
    case NotWritten::kForeignWriter: return "foreign_writer";
    case NotWritten::kConflict: return "conflict";
    case NotWritten::kRepeat: return "repeat";
    case NotWritten::kCount: break;
  }
  return "unknown";
}

namespace {

using ConfigMsg = calib_msg_CalibrationConfig;
using CatalogueMsg = calib_msg_MarkerCatalogue;
using TruthMsg = calib_msg_Truth;
using ExposureTruthMsg = calib_msg_ExposureTruth;
using TickMsg = calib_msg_SimTick;

std::string run_hex(std::uint32_t id) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%08x", id);
  return b;
}

template <std::size_t N>
std::string bounded(const char (&s)[N]) {
  return std::string(s, strnlen(s, N));
}

template <class Msg>
const char* topic_of() {
  return dds::topic_name(dds::TopicOf<Msg>::id);
}

// The bytes of every field a sample type declares (state_fields): two samples
// with the same bytes are the same sample, every double bit for bit.
struct FieldBytes {
  std::string bytes;
  template <class... F>
  void operator()(const F&... f) {
    (bytes.append(reinterpret_cast<const char*>(&f), sizeof f), ...);
  }
};
template <class T>
std::string field_bytes(const T& x) {
  FieldBytes b;
  T::state_fields(b, x);
  return b.bytes;
}
template <class T>
bool same_rows(const std::vector<T>& a, const std::vector<T>& b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(),
                    [](const T& x, const T& y) { return field_bytes(x) == field_bytes(y); });
}
bool same_bits(const double* a, const double* b, std::size_t n) { return std::memcmp(a, b, n * sizeof(double)) == 0; }

template <class M, class... F>
bool same_members(const M& a, const M& b, F M::*... f) {
  return ((std::memcmp(&(a.*f), &(b.*f), sizeof(a.*f)) == 0) && ...);
}

// The key a topic's samples are kept by, and when two with one key are the same sample.
std::uint32_t key_of(const ConfigMsg&) { return 0; }
std::uint32_t key_of(const CatalogueMsg&) { return 0; }
std::uint32_t key_of(const TruthMsg&) { return 0; }
template <class Msg>
std::uint32_t key_of(const Msg& m) {
  return m.seq;
}

bool same(const ConfigMsg& a, const ConfigMsg& b) { return dds::same_content(a, b); }
bool same(const CatalogueMsg& a, const CatalogueMsg& b) { return dds::same_content(a, b); }
bool same(const TruthMsg& a, const TruthMsg& b) {
  return same_members(a, b, &TruthMsg::seed, &TruthMsg::variant, &TruthMsg::n_trackers, &TruthMsg::theta_true,
                      &TruthMsg::C_EK_true, &TruthMsg::C_EK_model, &TruthMsg::focal_length_true,
                      &TruthMsg::focal_length_model, &TruthMsg::ticks, &TruthMsg::exposure_truths) &&
         bounded(a.scenario) == bounded(b.scenario) && bounded(a.scenario_sha256) == bounded(b.scenario_sha256);
}
bool same(const ExposureTruthMsg& a, const ExposureTruthMsg& b) {
  return same_members(a, b, &ExposureTruthMsg::image_id, &ExposureTruthMsg::t, &ExposureTruthMsg::theta_true);
}
bool same(const TickMsg& a, const TickMsg& b) {
  return same_members(a, b, &TickMsg::t, &TickMsg::n_star_tracker, &TickMsg::n_gps, &TickMsg::n_centroid_batch,
                      &TickMsg::last);
}
// A sensor message: the same samples, bit for bit.
template <class Msg>
std::string sample_bytes(const Msg& m) {
  std::string bytes;
  dds::for_each_sample(m, [&](const auto& x) { bytes += field_bytes(x); });
  return bytes;
}
template <class Msg>
bool same(const Msg& a, const Msg& b) {
  return sample_bytes(a) == sample_bytes(b);
}

// The variant's vector of input S, to fill.
template <InputSample S>
std::vector<S>& rows_of(sim::VariantData& v) {
  return v.*std::get<std::vector<S> sim::VariantData::*>(sim::kRecordedInputs);
}

// The first thing that differs between what was written and what was read back.
std::string first_difference(const sim::DataSet& a, const sim::DataSet& b) {
  std::string diff;
  for_each_input([&]<class S>(std::type_identity<S>) {
    if (!same_rows(sim::recorded<S>(a.v), sim::recorded<S>(b.v))) diff += std::string(InputTraits<S>::name) + " rows; ";
  });
  if (!same_rows(a.v.catalogue, b.v.catalogue)) diff += "catalogue; ";
  if (field_bytes(a.v.camera_model) != field_bytes(b.v.camera_model)) diff += "camera; ";
  if (!same_bits(a.v.C_EK_model.data(), b.v.C_EK_model.data(), 9)) diff += "C_EK_model; ";
  if (field_bytes(a.v.eop) != field_bytes(b.v.eop)) diff += "time and Earth orientation; ";
  const SensorNoise &na = a.noise, &nb = b.noise;
  const double sa[] = {na.gps_sigma_m, na.catalogue_sigma_m, na.image_sigma_m, na.focal_rel_sigma};
  const double sb[] = {nb.gps_sigma_m, nb.catalogue_sigma_m, nb.image_sigma_m, nb.focal_rel_sigma};
  if (!same_bits(sa, sb, 4) || !same_bits(na.star_tracker_sigma_rad.data(), nb.star_tracker_sigma_rad.data(), 3)) {
    diff += "noise; ";
  }
  if (a.v.n_trackers != b.v.n_trackers || a.marker_ids != b.marker_ids ||
      a.v.calibration_marker_ids != b.v.calibration_marker_ids || a.name != b.name || a.description != b.description) {
    diff += "manifest; ";
  }
  if (!calib::same_bits(a.onboard, b.onboard)) diff += "onboard settings; ";
  if (a.has_truth != b.has_truth ||
      (a.has_truth && (!same_bits(a.v.truth.theta.data(), b.v.truth.theta.data(), 3) ||
                       !same_bits(a.v.truth.C_EK.data(), b.v.truth.C_EK.data(), 9) ||
                       !same_bits(&a.v.truth.focal_length_m, &b.v.truth.focal_length_m, 1)))) {
    diff += "truth; ";
  }
  if (!std::equal(a.truth_theta.begin(), a.truth_theta.end(), b.truth_theta.begin(), b.truth_theta.end(),
                  [](const sim::ExposureTheta& x, const sim::ExposureTheta& y) {
                    return x.image_id == y.image_id && same_bits(&x.t_s, &y.t_s, 1) &&
                           same_bits(x.theta.data(), y.theta.data(), 3);
                  })) {
    diff += "truth_theta; ";
  }
  return diff;
}

}  // namespace

// ---------------------------------------------------------------- taking samples

template <class Msg>
void RunRecording::classify(const Msg& m, dds_instance_handle_t writer) {
  RecordedStream<Msg>& s = stream<Msg>();
  const auto skip = [&](NotWritten r) { ++s.not_written[static_cast<int>(r)]; };
  if (m.run_id != run_) {
    other_runs_.insert(m.run_id);
    return skip(NotWritten::kOtherRun);
  }
  if (s.writer == 0) s.writer = writer;
  if (writer != s.writer) return skip(NotWritten::kForeignWriter);
  const auto [it, fresh] = s.rows.emplace(key_of(m), m);
  if (!fresh) skip(same(it->second, m) ? NotWritten::kRepeat : NotWritten::kConflict);
}

template <class Msg>
void RunRecording::take_sample(const Msg& m, dds_instance_handle_t writer) {
  if (adopted_) return classify(m, writer);
  stream<Msg>().pending.emplace_back(m, writer);
}

// The run is the first config's: what was held until then is classified now.
void RunRecording::take(const ConfigMsg& m, dds_instance_handle_t writer) {
  if (adopted_) return classify(m, writer);
  adopted_ = true;
  run_ = m.run_id;
  classify(m, writer);
  std::apply([&](auto&... s) { (flush_pending(s), ...); }, streams_);
}

template <class Msg>
void RunRecording::flush_pending(RecordedStream<Msg>& s) {
  const auto held = std::move(s.pending);
  s.pending.clear();
  for (const auto& [m, writer] : held) classify(m, writer);
}

void RunRecording::take(const CatalogueMsg& m, dds_instance_handle_t writer) { take_sample(m, writer); }
void RunRecording::take(const TruthMsg& m, dds_instance_handle_t writer) { take_sample(m, writer); }
void RunRecording::take(const ExposureTruthMsg& m, dds_instance_handle_t writer) { take_sample(m, writer); }
void RunRecording::take(const calib_msg_StarTrackerAttitude& m, dds_instance_handle_t writer) { take_sample(m, writer); }
void RunRecording::take(const calib_msg_GpsFix& m, dds_instance_handle_t writer) { take_sample(m, writer); }
void RunRecording::take(const calib_msg_CentroidBatch& m, dds_instance_handle_t writer) { take_sample(m, writer); }
void RunRecording::take(const TickMsg& m, dds_instance_handle_t writer) { take_sample(m, writer); }

// ---------------------------------------------------------------- the end of the run

const TickMsg* RunRecording::last_tick() const {
  for (const auto& [seq, t] : stream<TickMsg>().rows) {
    if (t.last) return &t;
  }
  return nullptr;
}

bool RunRecording::has_truth() const { return !stream<TruthMsg>().rows.empty(); }

bool RunRecording::ended() const { return missing().empty(); }

std::string RunRecording::missing() const {
  if (!adopted_) return "calib_config (the run is not known yet)";
  std::vector<std::string> out;
  if (stream<CatalogueMsg>().rows.empty()) out.emplace_back("calib_catalogue");
  const TickMsg* last = last_tick();
  if (last == nullptr) {
    out.emplace_back("the run's last calib_sim_tick");
  } else {
    for_each_input([&]<class S>(std::type_identity<S>) {
      using Msg = dds::MsgOf<S>;
      const auto& rows = stream<Msg>().rows;
      const std::uint32_t want = last->*dds::InputWire<S>::announced;
      const std::uint32_t have = rows.empty() ? 0 : rows.rbegin()->first;
      if (have < want) {
        out.push_back(std::string(topic_of<Msg>()) + " up to seq " + std::to_string(want) + " (the last taken: " +
                      std::to_string(have) + ")");
      }
    });
  }
  if (has_truth()) {
    const std::uint32_t want = stream<TruthMsg>().rows.begin()->second.exposure_truths;
    const auto& rows = stream<ExposureTruthMsg>().rows;
    const std::uint32_t have = rows.empty() ? 0 : rows.rbegin()->first;
    if (have < want) {
      out.push_back(std::string(topic_of<ExposureTruthMsg>()) + " up to seq " + std::to_string(want) +
                    " (the last taken: " + std::to_string(have) + ")");
    }
  }
  std::string s;
  for (const auto& o : out) s += (s.empty() ? "" : "; ") + o;
  return s;
}

namespace {

std::string why_not_written(NotWritten r) {
  switch (r) {
    case NotWritten::kOtherRun: return "of another run than the config's: two runs mixed";
    case NotWritten::kForeignWriter:
      return "from a second writer of the topic (a rogue or a second sim): which writer calib-task took cannot be told";
    case NotWritten::kConflict: return "repeating a seq already taken (or a second sample of the run) with other content";
    case NotWritten::kRepeat:
    case NotWritten::kCount: break;
  }
  return to_string(r);
}

template <class Msg>
void check_stream(const RecordedStream<Msg>& s, std::vector<std::string>& refusals) {
  for (int r = 0; r < kNotWrittenCount; ++r) {
    if (s.not_written[r] == 0 || !refuses(static_cast<NotWritten>(r))) continue;
    refusals.push_back(std::string(topic_of<Msg>()) + ": " + std::to_string(s.not_written[r]) + " sample(s) " +
                       why_not_written(static_cast<NotWritten>(r)));
  }
}

// The run's samples of a topic are seq 1..n, every one of them.
template <class Msg>
void check_sequence(const std::map<std::uint32_t, Msg>& rows, std::uint32_t n, std::vector<std::string>& refusals,
                    const char* n_is = "the run's last tick's count): never stepped by calib-task") {
  const auto in_range = static_cast<std::uint32_t>(
      std::count_if(rows.begin(), rows.end(), [&](const auto& r) { return r.first >= 1 && r.first <= n; }));
  const std::string topic = topic_of<Msg>();
  if (in_range < n) {
    std::uint32_t first = 1;
    while (rows.count(first) > 0) ++first;
    refusals.push_back(topic + ": " + std::to_string(n - in_range) + " of the " + std::to_string(n) +
                       " samples of the run never arrived (the first: seq " + std::to_string(first) +
                       "): the recorder joined after the run had begun, or lost them; start it before calib-sim "
                       "and give calib-sim --wait-recorders 1");
  }
  if (rows.size() > in_range) {
    refusals.push_back(topic + ": " + std::to_string(rows.size() - in_range) + " sample(s) with a seq outside 1.." +
                       std::to_string(n) + " (" + n_is);
  }
}

std::string counts_text(const TickMsg& t) {
  return "(" + std::to_string(t.n_star_tracker) + ", " + std::to_string(t.n_gps) + ", " +
         std::to_string(t.n_centroid_batch) + ")";
}

std::string number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

}  // namespace

void RunRecording::check_streams(std::vector<std::string>& refusals) const {
  std::apply([&](const auto&... s) { (check_stream(s, refusals), ...); }, streams_);
  if (!other_runs_.empty()) {
    std::string list;
    for (const std::uint32_t id : other_runs_) list += (list.empty() ? "" : ", ") + run_hex(id);
    refusals.push_back("samples of two runs mixed: the run is " + run_hex(run_) + " (its first calib_config), also seen: " +
                       list);
  }
  const TickMsg& last = *last_tick();
  for_each_input([&]<class S>(std::type_identity<S>) {
    check_sequence(stream<dds::MsgOf<S>>().rows, last.*dds::InputWire<S>::announced, refusals);
  });
  check_sequence(stream<TickMsg>().rows, last.seq, refusals);
  const std::uint32_t exposures = has_truth() ? stream<TruthMsg>().rows.begin()->second.exposure_truths : 0;
  check_sequence(stream<ExposureTruthMsg>().rows, exposures, refusals,
                 "the exposure truths the run's calib_truth announces, none without it)");
}

void RunRecording::check_setup(std::vector<std::string>& refusals) const {
  const ConfigMsg& cfg = stream<ConfigMsg>().rows.begin()->second;
  dds::RunSetup setup;
  const char* field = nullptr;
  if (dds::from_msg(cfg, setup, &field) != Status::kOk) {
    refusals.push_back(std::string("calib_config: refused by calib-task's checks (") + (field ? field : "?") +
                       "): calib-task did not run this configuration");
  }
  const CatalogueMsg& cat = stream<CatalogueMsg>().rows.begin()->second;
  std::vector<CatalogueEntry> entries(kMaxCatalogueEntries);
  const char* why = nullptr;
  if (dds::from_msg(cat, entries.data(), kMaxCatalogueEntries, &why) < 0) {
    refusals.push_back(std::string("calib_catalogue: refused by calib-task's checks (") + (why ? why : "?") + ")");
  }
  if (cat.count != cfg.catalogue_count) {
    refusals.push_back("calib_catalogue: " + std::to_string(cat.count) + " entries, calib_config announces " +
                       std::to_string(cfg.catalogue_count) + ": calib-task would not have configured the run");
  }
}

// The format has no ticks: calib-sim --replay plays the rig's ticks of the
// samples (sim::rig_tick_times with the task's max_wait_s, sil_tick_times).
// The run's own ticks must be those, with the same cumulative counts.
void RunRecording::check_ticks(const sim::DataSet& set, std::vector<std::string>& refusals) const {
  dds::RunSetup setup;
  (void)dds::from_msg(stream<ConfigMsg>().rows.begin()->second, setup);
  const std::vector<double> replay = sim::rig_tick_times(set.v, dds::task_config(setup).max_wait_s);
  const auto& ticks = stream<TickMsg>().rows;
  const std::string why = " (the data-set format carries no ticks; the replay derives them from the samples)";
  if (replay.size() != ticks.size()) {
    refusals.push_back("calib_sim_tick: the run has " + std::to_string(ticks.size()) +
                       " ticks, calib-sim --replay of its samples plays " + std::to_string(replay.size()) + why);
    return;
  }
  sim::PlaybackCursor cursor;
  dds::WirePacker packer;  // the replay's messages, as calib-sim packs them
  packer.start(run_);
  std::size_t k = 0;
  for (const auto& [seq, tick] : ticks) {
    packer.tick([&](auto&& sink) { sim::deliver_until(set.v, replay[k], cursor, sink); }, [](auto, const auto&) {});
    TickMsg want{};
    want.t = replay[k];
    packer.announce(want);
    want.last = k + 1 == replay.size();
    if (!same(tick, want)) {
      refusals.push_back("calib_sim_tick seq " + std::to_string(seq) + ": t = " + number(tick.t) + " s, counts " +
                         counts_text(tick) + (tick.last ? ", last" : "") + "; calib-sim --replay plays t = " +
                         number(want.t) + " s, counts " + counts_text(want) + (want.last ? ", last" : "") + why);
      return;
    }
    ++k;
  }
}

sim::DataSet RunRecording::build(const std::string& origin) const {
  sim::DataSet d;
  const ConfigMsg& cfg = stream<ConfigMsg>().rows.begin()->second;
  dds::RunSetup setup;
  (void)dds::from_msg(cfg, setup);
  sim::VariantData& v = d.v;
  v.camera_model = setup.camera;
  v.C_EK_model = setup.C_EK_model;
  v.eop = setup.eop;
  v.n_trackers = setup.n_trackers;
  v.truth.focal_length_model_m = setup.camera.focal_length_m;
  d.noise = setup.noise;
  d.onboard = setup.onboard;  // the manifest's [onboard] table: what the task ran, replayed as it is
  for_each_input([&]<class S>(std::type_identity<S>) {
    for (const auto& [seq, m] : stream<dds::MsgOf<S>>().rows) {
      dds::for_each_sample(m, [&](const S& x) { rows_of<S>(v).push_back(x); });
    }
  });
  v.catalogue.resize(kMaxCatalogueEntries);
  v.catalogue.resize(static_cast<std::size_t>(
      std::max(0, dds::from_msg(stream<CatalogueMsg>().rows.begin()->second, v.catalogue.data(), kMaxCatalogueEntries))));
  // The manifest's marker ids are the ones the run names; every one is a tie point
  // (which markers a bundle adjustment should use is the analyst's choice, not on the wire).
  std::set<std::uint32_t> ids;
  for (const auto& c : v.centroids) ids.insert(c.marker_id);
  for (const auto& e : v.catalogue) ids.insert(e.marker_id);
  d.marker_ids.assign(ids.begin(), ids.end());
  v.calibration_marker_ids = d.marker_ids;
  const std::string scenario = bounded(cfg.scenario);
  d.name = (scenario.empty() ? std::string("rig") : scenario) + "-run-" + run_hex(run_);
  d.description = "rig run " + run_hex(run_) + " (scenario '" + scenario + "') recorded by calib-ground record";
  if (has_truth()) {
    const TruthMsg& t = stream<TruthMsg>().rows.begin()->second;
    d.has_truth = true;
    v.truth.theta = dds::vec3_from(t.theta_true);
    v.truth.C_EK = dds::mat3_from(t.C_EK_true);
    v.truth.focal_length_m = t.focal_length_true;
    v.seed = t.seed;
    v.k = t.variant;
    const std::string sha = bounded(t.scenario_sha256);
    d.description += "; the sim's truth: " + (sha.empty() ? std::string() : "scenario file sha256 " + sha + ", ") +
                     "seed " + std::to_string(t.seed) + ", variant " + std::to_string(t.variant) + ", " +
                     std::to_string(t.n_trackers) + " tracker(s)";
    for (const auto& [seq, e] : stream<ExposureTruthMsg>().rows) {
      d.truth_theta.push_back(sim::ExposureTheta{e.t, e.image_id, dds::vec3_from(e.theta_true)});
    }
    if (!d.truth_theta.empty()) d.description += ", theta moving (at " + std::to_string(d.truth_theta.size()) + " exposures)";
  }
  if (!origin.empty()) d.description += "; " + origin;
  return d;
}

RunRecording::Result RunRecording::finish(const std::string& origin) const {
  Result r;
  if (!ended()) {
    r.refusals.push_back("the run has not ended: waiting for " + missing());
    return r;
  }
  check_streams(r.refusals);
  check_setup(r.refusals);
  if (!r.refusals.empty()) return r;
  r.set = build(origin);
  check_ticks(r.set, r.refusals);
  return r;
}

// ---------------------------------------------------------------- reports

namespace {

template <class Msg>
void report_stream(const RecordedStream<Msg>& s, bool written, std::string& out) {
  std::size_t skipped = 0;
  for (const std::size_t n : s.not_written) skipped += n;
  char line[160];
  std::snprintf(line, sizeof line, "  %-20s taken %7zu  written %7zu", topic_of<Msg>(),
                s.rows.size() + skipped + s.pending.size(), written ? s.rows.size() : 0);
  out += line;
  std::string why;
  if (!written && !s.rows.empty()) why += ", " + std::to_string(s.rows.size()) + " of the run (not recorded)";
  for (int r = 0; r < kNotWrittenCount; ++r) {
    if (s.not_written[r] > 0) why += ", " + std::to_string(s.not_written[r]) + " " + to_string(static_cast<NotWritten>(r));
  }
  if (!s.pending.empty()) why += ", " + std::to_string(s.pending.size()) + " before any calib_config (run unknown)";
  out += why.empty() ? std::string("\n") : "  not written: " + why.substr(2) + "\n";
}

}  // namespace

std::string RunRecording::report(bool written) const {
  std::string out;
  std::apply([&](const auto&... s) { (report_stream(s, written, out), ...); }, streams_);
  return out;
}

std::size_t RunRecording::not_written(const char* topic, NotWritten r) const {
  std::size_t n = 0;
  std::apply(
      [&]<class... Msg>(const RecordedStream<Msg>&... s) {
        ((n += std::strcmp(topic_of<Msg>(), topic) == 0 ? s.not_written[static_cast<int>(r)] : 0), ...);
      },
      streams_);
  return n;
}

// ---------------------------------------------------------------- writing

std::string write_and_verify(const sim::DataSet& set, const std::string& dir) {
  const fs::path manifest = fs::path(dir) / "manifest.toml";
  const auto refuse = [&](const std::string& why) {
    std::error_code ec;
    fs::remove(manifest, ec);
    return why;
  };
  try {
    sim::write_dataset(dir, set);
  } catch (const sim::DataSetError& e) {
    return refuse(std::string("cannot be written as a data set: ") + e.what());
  }
  sim::DataSet back;
  try {
    back = sim::read_dataset(dir);
  } catch (const sim::DataSetError& e) {
    return refuse(std::string("a sample does not fit the data-set format (its reader refuses it): ") + e.what());
  }
  const std::string diff = first_difference(set, back);
  if (!diff.empty()) return refuse("the folder does not read back as recorded, bit for bit: " + diff);
  return {};
}

}  // namespace calib::ground
