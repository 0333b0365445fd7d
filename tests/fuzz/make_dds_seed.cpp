// Writes a seed for fuzz_dds_messages: the messages of a real run (the SIL's
// configuration, catalogue and first sensor samples of the Table 3 scenario,
// variant 0), laid out as the harness reads them. Random bytes almost never
// make a configuration CalibrationTask::init accepts; from this seed the
// fuzzer mutates one field at a time. Used once to make corpus/dds_messages/
// (docs/testing.md); kept so the seed can be remade when a message changes.
//   make_dds_seed OUT_FILE
#include <cstdio>
#include <vector>

#include "calib/dds/convert.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"

namespace {
std::vector<unsigned char> g_out;
template <class T>
void put(const T& v) {
  const auto* p = reinterpret_cast<const unsigned char*>(&v);
  g_out.insert(g_out.end(), p, p + sizeof v);
}
void put_u8(unsigned v) { g_out.push_back(static_cast<unsigned char>(v)); }
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_dds_seed OUT_FILE\n");
    return 2;
  }
  const calib::sim::ScenarioConfig cfg = calib::sim::load_scenario(CALIB_FUZZ_SCENARIO);
  const calib::sim::VariantData v = calib::sim::Simulator(cfg).run_variant(cfg.seed, 0);
  calib::dds::RunSetup setup;
  setup.camera = v.camera_model;
  setup.C_EK_model = v.C_EK_model;
  setup.eop = v.eop;
  setup.n_trackers = v.n_trackers;
  setup.noise = calib::sim::sensor_noise(cfg);
  setup.catalogue_count = static_cast<std::uint32_t>(v.catalogue.size());
  calib_msg_CalibrationConfig m{};
  calib::dds::to_msg(setup, 1, "table3", m);
  put(m);
  // The catalogue: count, then entries as the harness reads them (u8 length / 4 scaled).
  calib_msg_MarkerCatalogue cat{};
  (void)calib::dds::to_msg(v.catalogue.data(), static_cast<int>(v.catalogue.size()), 1, cat);
  put_u8(static_cast<unsigned>(v.catalogue.size()));
  const unsigned quarters = static_cast<unsigned>(v.catalogue.size() * 4);
  put_u8(quarters);
  const auto* e = reinterpret_cast<const unsigned char*>(&cat.entries);
  g_out.insert(g_out.end(), e, e + quarters * sizeof(cat.entries[0]) / 4);
  put_u8(0);
  // A few sensor samples of each kind.
  for (std::size_t i = 0; i < 8; ++i) {
    calib_msg_StarTrackerAttitude a{};
    calib::dds::to_msg(v.star_tracker[i], 1, static_cast<std::uint32_t>(i + 1), a);
    put_u8(0);
    put(a);
    calib_msg_GpsFix g{};
    calib::dds::to_msg(v.gps[i / 2], 1, static_cast<std::uint32_t>(i / 2 + 1), g);
    put_u8(1);
    put(g);
  }
  // One batch of an image's first four centroids: its header and four entries, as the harness reads it.
  static calib_msg_CentroidBatch b{};
  b.run_id = 1;
  b.seq = 1;
  for (std::size_t i = 0; i < 4; ++i) calib::dds::to_msg(v.centroids[i], b.centroids[b.count++]);
  put_u8(2);
  put_u8(b.count);
  const auto* bb = reinterpret_cast<const unsigned char*>(&b);
  g_out.insert(g_out.end(), bb, bb + sizeof b - sizeof b.centroids + b.count * sizeof b.centroids[0]);
  std::FILE* f = std::fopen(argv[1], "wb");
  if (f == nullptr || std::fwrite(g_out.data(), 1, g_out.size(), f) != g_out.size() || std::fclose(f) != 0) {
    std::fprintf(stderr, "make_dds_seed: cannot write %s\n", argv[1]);
    return 1;
  }
  std::printf("wrote %zu bytes to %s\n", g_out.size(), argv[1]);
  return 0;
}
