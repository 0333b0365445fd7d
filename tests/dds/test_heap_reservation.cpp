// calib-task's reserved heap (fsw/app/heap_reservation.hpp): after
// reserve_heap, allocations are cut from pages already resident, so writing
// them faults no page in; without it the same allocations fault one page in
// per 4 kB. mallopt's settings are for the whole process, so each case runs in
// a child of its own (fork: single-threaded here, no DDS). Not in a sanitizer
// build: its malloc is not glibc's (reserve_heap says so; the normal build
// runs this test).
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>

#include "calib/app/heap_reservation.hpp"

namespace {

using calib::app::heap_account;
using calib::app::HeapReservation;
using calib::app::reserve_heap;

constexpr std::size_t kMiB = std::size_t{1} << 20U;
constexpr std::size_t kBlock = 64 * 1024;  // below glibc's default mmap threshold: from the heap
constexpr int kBlocks = 32;                // 2 MiB in all, 512 pages

struct ChildResult {
  int reservation{-1};  // HeapReservation, or -1 if the child failed
  long faults{-1};      // minor page faults while the blocks were allocated and written
  std::size_t arena_bytes{0};
  std::size_t mapped_bytes{0};  // after a 1 MiB allocation (glibc would mmap it on its own)
};

// In a child: reserve `reserve` bytes (0: glibc's defaults), then allocate and
// write kBlocks blocks of kBlock bytes, counting the page faults.
ChildResult in_child(std::size_t reserve) {
  int fds[2];
  if (pipe(fds) != 0) return {};
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    ChildResult r;
    r.reservation = static_cast<int>(reserve_heap(reserve));
    static volatile char* blocks[kBlocks];  // static: no allocation while counting
    const long before = heap_account().minor_faults;
    for (auto& b : blocks) {
      b = static_cast<volatile char*>(std::malloc(kBlock));
      for (std::size_t at = 0; at < kBlock; at += 4096) b[at] = 1;
    }
    r.faults = heap_account().minor_faults - before;
    auto* big = static_cast<volatile char*>(std::malloc(kMiB));  // volatile: the compiler keeps the pair
    big[0] = 1;
    r.arena_bytes = heap_account().arena_bytes;
    r.mapped_bytes = heap_account().mapped_bytes;
    std::free(const_cast<char*>(big));
    (void)!write(fds[1], &r, sizeof r);
    _exit(0);
  }
  close(fds[1]);
  ChildResult r;
  if (pid < 0 || read(fds[0], &r, sizeof r) != static_cast<ssize_t>(sizeof r)) r = {};
  close(fds[0]);
  int status = 0;
  if (pid > 0) (void)waitpid(pid, &status, 0);
  return r;
}

TEST(HeapReservation, ZeroBytesChangesNothing) { EXPECT_EQ(reserve_heap(0), HeapReservation::kOff); }

TEST(HeapReservation, AllocationsAfterItFaultNoPageIn) {
  const ChildResult reserved = in_child(8 * kMiB);
  ASSERT_EQ(reserved.reservation, static_cast<int>(HeapReservation::kReserved));
  EXPECT_GE(reserved.arena_bytes, 8 * kMiB);
  EXPECT_EQ(reserved.mapped_bytes, 0U) << "a large chunk was mapped apart";
  // The blocks' 512 pages were written at the reservation: at most the odd
  // page of the child's own (its stack, the C library's state).
  EXPECT_LE(reserved.faults, 8);
  std::printf("page faults: %ld reserved, ", reserved.faults);

  // The control: glibc's defaults fault about every page of the blocks in.
  const ChildResult defaults = in_child(0);
  ASSERT_EQ(defaults.reservation, static_cast<int>(HeapReservation::kOff));
  std::printf("%ld with glibc's defaults\n", defaults.faults);
  EXPECT_GE(defaults.faults, 256);
  EXPECT_GT(defaults.mapped_bytes, 0U) << "glibc's default mmap threshold is 128 kB";
}

}  // namespace
