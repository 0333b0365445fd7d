#pragma once
// calib-task's non-volatile memory: one checkpoint file (docs/reliability.md
// "Warm restart").
//
// File = 24-byte header + payload. Header: the magic "CALIBCKP", the format
// version, the payload size, the CRC-32 (zlib's) of the first 16 header bytes
// and the payload, 4 reserved bytes. A save writes `path.tmp`, fsyncs it,
// renames it over `path` and fsyncs the folder, so a crash at any point leaves
// either the old or the new checkpoint, never a torn one.
//
// Flight rules: the buffer is a member (no heap), errors are values, POSIX I/O only.
#include <array>
#include <climits>
#include <cstddef>
#include <cstdint>

#include "calib/task/calibration_task.hpp"

namespace calib::app {

// What load() found. Every value but kValid means a cold start.
enum class CheckpointLoad : std::uint8_t {
  kNotConfigured = 0,  // no --checkpoint
  kMissing,            // no file: a first start
  kValid,              // resumed (or to be resumed once the run's configuration arrives)
  kTruncated,          // shorter than its header says
  kNotACheckpoint,     // no magic
  kWrongVersion,       // another format version or payload size: written by another build
  kCorrupt,            // CRC mismatch
  kReadError,          // open/read failed for another reason than a missing file
  kAbandoned,          // valid, but the sim plays another run (or that run ended): not resumed
  kCount
};

constexpr const char* to_string(CheckpointLoad c) {
  switch (c) {
    case CheckpointLoad::kNotConfigured: return "not_configured";
    case CheckpointLoad::kMissing: return "missing";
    case CheckpointLoad::kValid: return "valid";
    case CheckpointLoad::kTruncated: return "truncated";
    case CheckpointLoad::kNotACheckpoint: return "not_a_checkpoint";
    case CheckpointLoad::kWrongVersion: return "wrong_version";
    case CheckpointLoad::kCorrupt: return "corrupt";
    case CheckpointLoad::kReadError: return "read_error";
    case CheckpointLoad::kAbandoned: return "abandoned";
    case CheckpointLoad::kCount: break;
  }
  return "unknown";
}

class CheckpointStore {
 public:
  static constexpr std::size_t kHeaderBytes = 24;
  // Room for the task's image (never larger than the object: no padding is
  // written) and the node's part.
  static constexpr std::size_t kPayloadCapacity = sizeof(CalibrationTask) + 16384;

  // False if the path does not fit (PATH_MAX with its ".tmp").
  bool set_path(const char* path);
  [[nodiscard]] bool enabled() const { return path_[0] != '\0'; }
  [[nodiscard]] const char* path() const { return path_; }

  // Reads the file and checks it against `format` and `payload_size`.
  CheckpointLoad load(std::uint32_t format, std::size_t payload_size);
  // The payload of the last valid load(), or the buffer a save fills.
  [[nodiscard]] const std::uint8_t* payload() const { return buffer_.data() + kHeaderBytes; }
  [[nodiscard]] std::uint8_t* payload() { return buffer_.data() + kHeaderBytes; }

  // Writes the first payload_size bytes of payload() atomically. False on any
  // I/O error (the previous checkpoint then stays).
  bool save(std::uint32_t format, std::size_t payload_size);

 private:
  char path_[PATH_MAX]{};
  char tmp_path_[PATH_MAX]{};
  char dir_path_[PATH_MAX]{};
  std::array<std::uint8_t, kHeaderBytes + kPayloadCapacity> buffer_{};
};

}  // namespace calib::app
