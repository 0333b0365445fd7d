#include "calib/app/checkpoint_store.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

namespace calib::app {

namespace {
constexpr char kMagic[8] = {'C', 'A', 'L', 'I', 'B', 'C', 'K', 'P'};
constexpr std::size_t kCrcAt = 16;  // the CRC covers the header before it and the payload

void put_u32(std::uint8_t* p, std::uint32_t v) { std::memcpy(p, &v, sizeof v); }
std::uint32_t get_u32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  std::memcpy(&v, p, sizeof v);
  return v;
}

std::uint32_t crc_of(const std::uint8_t* file, std::size_t payload_size) {
  uLong crc = crc32(0L, Z_NULL, 0);
  crc = crc32(crc, file, static_cast<uInt>(kCrcAt));
  crc = crc32(crc, file + CheckpointStore::kHeaderBytes, static_cast<uInt>(payload_size));
  return static_cast<std::uint32_t>(crc);
}

// Reads up to n bytes; the count read, or -1 on an error.
long read_all(int fd, std::uint8_t* p, std::size_t n) {
  std::size_t got = 0;
  while (got < n) {
    const ssize_t r = ::read(fd, p + got, n - got);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return -1;
    if (r == 0) break;
    got += static_cast<std::size_t>(r);
  }
  return static_cast<long>(got);
}

bool write_all(int fd, const std::uint8_t* p, std::size_t n) {
  std::size_t put = 0;
  while (put < n) {
    const ssize_t w = ::write(fd, p + put, n - put);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    put += static_cast<std::size_t>(w);
  }
  return true;
}
}  // namespace

bool CheckpointStore::set_path(const char* path) {
  path_[0] = '\0';
  if (path == nullptr || path[0] == '\0') return false;
  const int n = std::snprintf(tmp_path_, sizeof tmp_path_, "%s.tmp", path);
  if (n < 0 || static_cast<std::size_t>(n) >= sizeof tmp_path_) return false;
  std::snprintf(path_, sizeof path_, "%s", path);
  // The folder to fsync after the rename: everything before the last '/'.
  const char* slash = std::strrchr(path_, '/');
  if (slash == nullptr) {
    std::snprintf(dir_path_, sizeof dir_path_, ".");
  } else {
    std::snprintf(dir_path_, sizeof dir_path_, "%.*s", static_cast<int>(slash == path_ ? 1 : slash - path_), path_);
  }
  return true;
}

CheckpointLoad CheckpointStore::load(std::uint32_t format, std::size_t payload_size) {
  if (!enabled()) return CheckpointLoad::kNotConfigured;
  if (payload_size > kPayloadCapacity) return CheckpointLoad::kWrongVersion;
  const int fd = ::open(path_, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return errno == ENOENT ? CheckpointLoad::kMissing : CheckpointLoad::kReadError;
  // One byte more than a valid file: a longer file is another layout.
  const long got = read_all(fd, buffer_.data(), kHeaderBytes + payload_size + 1);
  ::close(fd);
  if (got < 0) return CheckpointLoad::kReadError;
  const auto n = static_cast<std::size_t>(got);
  // A file that stops inside the magic (an empty one too) is a truncated checkpoint.
  const std::size_t magic_n = n < sizeof kMagic ? n : sizeof kMagic;
  if (std::memcmp(buffer_.data(), kMagic, magic_n) != 0) return CheckpointLoad::kNotACheckpoint;
  if (n < kHeaderBytes) return CheckpointLoad::kTruncated;
  const std::uint32_t file_format = get_u32(buffer_.data() + 8);
  const std::uint32_t file_size = get_u32(buffer_.data() + 12);
  if (file_format != format || file_size != payload_size) return CheckpointLoad::kWrongVersion;
  if (n < kHeaderBytes + payload_size) return CheckpointLoad::kTruncated;
  if (n > kHeaderBytes + payload_size) return CheckpointLoad::kWrongVersion;
  if (get_u32(buffer_.data() + kCrcAt) != crc_of(buffer_.data(), payload_size)) return CheckpointLoad::kCorrupt;
  return CheckpointLoad::kValid;
}

bool CheckpointStore::save(std::uint32_t format, std::size_t payload_size) {
  if (!enabled() || payload_size > kPayloadCapacity) return false;
  std::uint8_t* h = buffer_.data();
  std::memcpy(h, kMagic, sizeof kMagic);
  put_u32(h + 8, format);
  put_u32(h + 12, static_cast<std::uint32_t>(payload_size));
  put_u32(h + kCrcAt, crc_of(h, payload_size));
  put_u32(h + 20, 0);
  const int fd = ::open(tmp_path_, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return false;
  bool ok = write_all(fd, h, kHeaderBytes + payload_size) && ::fsync(fd) == 0;
  ok = ::close(fd) == 0 && ok;
  ok = ok && ::rename(tmp_path_, path_) == 0;
  if (ok) {
    // The rename is durable once the folder is.
    const int dir = ::open(dir_path_, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    ok = dir >= 0 && ::fsync(dir) == 0;
    if (dir >= 0) ::close(dir);
  }
  return ok;
}

}  // namespace calib::app
