// Fuzzes the DDS message conversions of calib-task (fsw/dds/convert.hpp) with
// arbitrary message contents, as a rogue or broken writer could send them: a
// CalibrationConfig and a MarkerCatalogue go through from_msg into
// CalibrationTask::init / load_catalogue, then sensor messages (a centroid
// batch unpacked as calib-task unpacks it) into on_input
// and a step. No crash, no undefined behaviour, and whatever init accepts is
// a configuration the task can run.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "calib/dds/convert.hpp"
#include "calib/dds/inputs.hpp"
#include "calib/task/calibration_task.hpp"
#include "fuzz_input.hpp"

namespace {

using calib::fuzz::FuzzInput;

void require(bool ok) {
  if (!ok) __builtin_trap();
}

// Messages as the wire delivers them: the bounded string always terminated.
calib_msg_CalibrationConfig config_from(FuzzInput& in) {
  calib_msg_CalibrationConfig m{};
  in.fill(&m, sizeof m);
  m.scenario[sizeof m.scenario - 1] = '\0';
  return m;
}

void feed_sensors(calib::CalibrationTask& task, FuzzInput& in) {
  for (int i = 0; i < 64 && !in.empty(); ++i) {
    switch (in.u8() % 4) {
      case 0: {
        calib_msg_StarTrackerAttitude m{};
        in.fill(&m, sizeof m);
        (void)task.on_input(calib::dds::from_msg(m));
        break;
      }
      case 1: {
        calib_msg_GpsFix m{};
        in.fill(&m, sizeof m);
        (void)task.on_input(calib::dds::from_msg(m));
        break;
      }
      case 2: {  // a batch's centroids, as calib-task unpacks them (none if its count is out of range)
        static calib_msg_CentroidBatch m;
        m = calib_msg_CentroidBatch{};
        const std::size_t entries = in.u8() % (calib_msg_MAX_BATCH_CENTROIDS + 1);
        in.fill(&m, sizeof m - sizeof m.centroids + entries * sizeof m.centroids[0]);
        calib::dds::for_each_sample(m, [&](const calib::MarkerCentroid& c) { (void)task.on_input(c); });
        break;
      }
      default: (void)task.step(in.raw_double()); break;
    }
    require(task.estimate().theta_hat.allFinite() && task.estimate().P.allFinite());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static calib::CalibrationTask task;
  static calib_msg_MarkerCatalogue cat;  // 8 kB
  static calib::CatalogueEntry entries[calib::kMaxCatalogueEntries];
  FuzzInput in(data, size);

  const calib_msg_CalibrationConfig cfg = config_from(in);
  calib::dds::RunSetup setup;
  if (calib::dds::from_msg(cfg, setup) != calib::Status::kOk) return 0;
  const calib::TaskConfig tc = calib::dds::task_config(setup);
  if (task.init(tc) != calib::Status::kOk) return 0;
  require(task.config().onboard.P0.allFinite());

  cat = calib_msg_MarkerCatalogue{};
  cat.count = in.u8();  // small counts are the interesting ones; over-bound ones come from fill
  in.fill(&cat.entries, in.u8() * sizeof(cat.entries[0]) / 4);
  if (in.u8() == 0xff) in.fill(&cat, sizeof cat);
  const int n = calib::dds::from_msg(cat, entries, calib::kMaxCatalogueEntries);
  require(n <= calib::kMaxCatalogueEntries);
  if (n >= 0) (void)task.load_catalogue(entries, n);
  feed_sensors(task, in);
  return 0;
}
