// Fuzzes the flight task's input sequence: any order of init, load_catalogue,
// on_input (the three inputs, realistic, perturbed or raw), begin_tick and
// step, over one variant of the paper's Table 3 scenario. Whatever the
// sequence: no crash, no undefined behaviour (ASan + UBSan in the fuzz build),
// the health counters balance after every call (fsw/task/README.md), and an
// estimate is always finite with a symmetric covariance.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "calib/sim/scenario.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"
#include "calib/task/calibration_task.hpp"
#include "calib/task/onboard_tuning.hpp"
#include "fuzz_input.hpp"

namespace {

using calib::fuzz::FuzzInput;

struct Fixture {
  calib::sim::VariantData v;
  calib::TaskConfig config;
  Fixture() {
    const calib::sim::ScenarioConfig cfg = calib::sim::load_scenario(CALIB_FUZZ_SCENARIO);
    v = calib::sim::Simulator(cfg).run_variant(cfg.seed, 0);
    config.onboard = calib::make_onboard_config(calib::sim::sensor_noise(cfg), v.camera_model, v.C_EK_model);
    config.onboard.gate_nis = 30.0;
    config.eop = v.eop;
    config.num_trackers = v.n_trackers;
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

void require(bool ok) {
  if (!ok) __builtin_trap();
}

void check_counters(const calib::InputCounters& c) {
  std::uint32_t sum = 0;
  for (const std::uint32_t r : c.rejected) sum += r;
  require(sum == c.rejected_total);
}

// The invariants of TaskHealth and the estimate after any call.
void check(const calib::CalibrationTask& task) {
  const calib::TaskHealth& h = task.health();
  check_counters(h.star_tracker);
  check_counters(h.gps);
  check_counters(h.centroid);
  require(h.star_tracker.received == h.star_tracker.accepted + h.star_tracker.rejected_total);
  require(h.gps.received == h.gps.accepted + h.gps.rejected_total);
  require(h.centroid.received == h.centroids_applied + h.centroids_pending + h.centroid.rejected_total);
  const calib::CalibrationEstimate& e = task.estimate();
  require(e.theta_hat.allFinite() && e.P.allFinite() && e.C_EK.allFinite());
  require((e.P - e.P.transpose()).cwiseAbs().maxCoeff() <= 1e-12 * (1.0 + e.P.cwiseAbs().maxCoeff()));
  require(e.markers_processed == e.accepted + e.rejected);
}

// The recorded streams and how far each has been delivered.
struct Streams {
  std::size_t tracker{0}, gps{0}, centroid{0};
  double tick{0.0};
};

void deliver_until(calib::CalibrationTask& task, const calib::sim::VariantData& v, Streams& s, double t) {
  while (s.tracker < v.star_tracker.size() && v.star_tracker[s.tracker].t_s <= t) (void)task.on_input(v.star_tracker[s.tracker++]);
  while (s.gps < v.gps.size() && v.gps[s.gps].t_s <= t) (void)task.on_input(v.gps[s.gps++]);
  while (s.centroid < v.centroids.size() && v.centroids[s.centroid].t_exposure_s <= t) {
    (void)task.on_input(v.centroids[s.centroid++]);
  }
}

template <class T>
const T& pick(const std::vector<T>& list, std::size_t& cursor, FuzzInput& in) {
  const std::size_t k = (cursor + in.u8()) % list.size();
  return list[k];
}

void raw_input(calib::CalibrationTask& task, FuzzInput& in) {
  switch (in.u8() % 3) {
    case 0: {
      calib::StarTrackerSample s;
      s.t_s = in.raw_double();
      s.q_IE.coeffs() << in.raw_double(), in.raw_double(), in.raw_double(), in.raw_double();
      s.tracker_id = in.u8();
      (void)task.on_input(s);
      break;
    }
    case 1: {
      calib::GpsFix g;
      g.t_s = in.raw_double();
      g.R_J << in.raw_double(), in.raw_double(), in.raw_double();
      g.V_J << in.raw_double(), in.raw_double(), in.raw_double();
      (void)task.on_input(g);
      break;
    }
    default: {
      calib::MarkerCentroid c;
      c.t_exposure_s = in.raw_double();
      c.image_id = in.u32();
      c.marker_id = in.u32();
      c.x_m = in.raw_double();
      c.y_m = in.raw_double();
      (void)task.on_input(c);
      break;
    }
  }
}

// A recorded sample near the delivery point, with its time and values nudged.
void perturbed_input(calib::CalibrationTask& task, const calib::sim::VariantData& v, Streams& s, FuzzInput& in) {
  switch (in.u8() % 3) {
    case 0: {
      calib::StarTrackerSample x = pick(v.star_tracker, s.tracker, in);
      x.t_s += in.step(0.05);
      x.q_IE.coeffs()(in.u8() % 4) += in.step(1e-6);
      (void)task.on_input(x);
      break;
    }
    case 1: {
      calib::GpsFix x = pick(v.gps, s.gps, in);
      x.t_s += in.step(0.05);
      x.R_J(in.u8() % 3) += in.step(10.0);
      (void)task.on_input(x);
      break;
    }
    default: {
      calib::MarkerCentroid x = pick(v.centroids, s.centroid, in);
      x.t_exposure_s += in.step(0.01);
      x.x_m += in.step(1e-5);
      x.y_m += in.step(1e-5);
      if (in.u8() < 16) x.marker_id = v.catalogue[in.u8() % v.catalogue.size()].marker_id;  // misidentified
      (void)task.on_input(x);
      break;
    }
  }
}

void reload_catalogue(calib::CalibrationTask& task, const calib::sim::VariantData& v, FuzzInput& in) {
  std::vector<calib::CatalogueEntry> cat = v.catalogue;
  const std::size_t n = in.u8() % (cat.size() + 1);
  cat.resize(n);
  if (!cat.empty() && in.u8() < 64) cat[in.u8() % cat.size()].r_J(in.u8() % 3) += in.step(50.0);
  if (!cat.empty() && in.u8() < 16) cat[0].marker_id = cat.back().marker_id;  // a duplicate id
  (void)task.load_catalogue(cat.data(), static_cast<int>(cat.size()));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static calib::CalibrationTask task;  // ~150 kB: not on the stack
  const Fixture& f = fixture();
  FuzzInput in(data, size);
  if (task.init(f.config) != calib::Status::kOk) __builtin_trap();
  (void)task.load_catalogue(f.v.catalogue.data(), static_cast<int>(f.v.catalogue.size()));
  Streams s;
  s.tick = f.v.star_tracker.front().t_s;
  for (int op = 0; op < 4096 && !in.empty(); ++op) {
    switch (in.u8() % 10) {
      case 0:  // the rig's tick: announce, deliver what is due, step
      case 1:
        s.tick += 0.25 * (1 + in.u8() % 8);
        task.begin_tick(s.tick);
        deliver_until(task, f.v, s, s.tick);
        (void)task.step(s.tick);
        break;
      case 2: task.begin_tick(s.tick + in.step(0.5)); break;
      case 3: (void)task.step(s.tick + in.step(0.5)); break;
      case 4: (void)task.step(in.raw_double()); break;
      case 5: perturbed_input(task, f.v, s, in); break;
      case 6: raw_input(task, in); break;
      case 7: reload_catalogue(task, f.v, in); break;
      case 8: {  // skip ahead in the recorded streams (lost samples)
        const std::size_t k = in.u8();
        s.tracker += k;
        s.gps += k / 2;
        s.centroid += k / 8;
        break;
      }
      default: {  // a new configuration: init with a perturbed copy
        calib::TaskConfig c = f.config;
        c.max_wait_s += in.step(0.1);
        c.num_trackers = 1 + in.u8() % 9;  // 9 is one too many
        c.onboard.gate_nis = in.u8() < 128 ? 0.0 : in.u8();
        (void)task.init(c);
        break;
      }
    }
    check(task);
  }
  return 0;
}
