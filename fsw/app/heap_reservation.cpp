#include "calib/app/heap_reservation.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <climits>
#include <cstdlib>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace calib::app {

HeapReservation reserve_heap(std::size_t bytes) {
  if (bytes == 0) return HeapReservation::kOff;
#if defined(__GLIBC__)
  // mallopt returns 0 when it is not glibc's (AddressSanitizer intercepts it).
  if (mallopt(M_ARENA_MAX, 1) == 0) return HeapReservation::kUnsupported;
  // Every chunk from the one heap: a chunk mmap'ed on its own would be given
  // back on free and mapped anew (new pages) the next time.
  (void)mallopt(M_MMAP_MAX, 0);
  (void)mallopt(M_TRIM_THRESHOLD, INT_MAX);
  auto* block = static_cast<volatile unsigned char*>(std::malloc(bytes));
  if (block == nullptr) return HeapReservation::kFailed;
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  for (std::size_t at = 0; at < bytes; at += page) block[at] = 0;
  block[bytes - 1] = 0;
  // Back into the top chunk, which is never trimmed: the pages stay resident.
  std::free(const_cast<unsigned char*>(block));
  return HeapReservation::kReserved;
#else
  return HeapReservation::kUnsupported;
#endif
}

HeapAccount heap_account() {
  HeapAccount a;
#if defined(__GLIBC__)
  const struct mallinfo2 m = mallinfo2();
  a.arena_bytes = m.arena;
  a.in_use_bytes = m.uordblks;
  a.mapped_bytes = m.hblkhd;
#endif
  struct rusage ru {};
  if (getrusage(RUSAGE_SELF, &ru) == 0) a.minor_faults = ru.ru_minflt;
  return a;
}

}  // namespace calib::app
