// The heap calib-task takes at start-up and keeps resident (docs/reliability.md,
// "Soak: the reserved heap").
//
// calib-task allocates nothing after init, but Cyclone DDS does, on its own
// threads: sample buffers, history nodes and freelist entries, whose number
// rises to a high-water mark when its threads lag. Left to glibc, each new
// high-water mark extends an arena by a page or two and the process's resident
// memory creeps up. So, as real-time Linux programs do, calib-task takes its
// heap at start-up: one malloc arena for every thread, no chunk of its own
// mmap, the top never given back, and `bytes` allocated, every page written
// and freed into the top. Later allocations are cut from pages already
// resident; the heap's account (in use against reserved) is reported at every
// end of run, so growth inside the reservation stays visible.
#pragma once

#include <cstddef>
#include <cstdint>

namespace calib::app {

enum class HeapReservation : std::uint8_t {
  kOff,          // bytes == 0: glibc's defaults
  kReserved,     // the heap holds at least `bytes`, resident
  kUnsupported,  // malloc is not glibc's (a sanitizer's, say): nothing done
  kFailed,       // the allocation of `bytes` failed (the settings are made)
};

// Must run before the process creates any thread (the arena setting applies to
// threads created later). No-op with bytes == 0.
HeapReservation reserve_heap(std::size_t bytes);

// The process's heap and page faults now; zeros where malloc is not glibc's.
struct HeapAccount {
  std::size_t arena_bytes{0};   // obtained from the system for the heap (sbrk)
  std::size_t in_use_bytes{0};  // allocated and not freed
  std::size_t mapped_bytes{0};  // chunks of their own mmap (0 while reserved)
  long minor_faults{0};         // page faults served without I/O since start (getrusage)
};
HeapAccount heap_account();

}  // namespace calib::app
