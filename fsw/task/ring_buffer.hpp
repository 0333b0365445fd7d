#pragma once
// Fixed-capacity FIFO ring buffer for time-ordered sensor samples.
//
// Storage is a std::array of 2 * Capacity elements in which every element is
// written twice, at slot i and at its mirror i + Capacity. The live elements
// therefore always form ONE contiguous run starting at data(), oldest first,
// whatever the wrap-around: the interpolation functions (pointer + count, the
// same functions the ground tool calls on std::vector data) can be applied to
// the buffer directly, without copying. The price is twice the memory and two
// copies per push; pops are O(1).
//
// The buffer does not know about time itself; the time-ordering rules (reject
// out-of-order samples, trim what can no longer be needed) are the owner's,
// helped by trim_keep_last_at_or_before().
//
// No heap, no exceptions: push_back() reports a full buffer by returning false.
#include <array>
#include <cstddef>

namespace calib {

template <class T, int Capacity>
class RingBuffer {
  static_assert(Capacity > 0, "RingBuffer capacity must be positive");

 public:
  static constexpr int kCapacity = Capacity;

  // Appends v as the newest element. Returns false (and changes nothing) when full.
  bool push_back(const T& v) {
    if (size_ == Capacity) return false;
    int slot = head_ + size_;
    if (slot >= Capacity) slot -= Capacity;
    storage_[static_cast<std::size_t>(slot)] = v;
    storage_[static_cast<std::size_t>(slot + Capacity)] = v;
    ++size_;
    return true;
  }

  // Removes the n oldest elements (all of them if n >= size()).
  void pop_front(int n = 1) {
    if (n <= 0) return;
    if (n >= size_) {
      clear();
      return;
    }
    head_ += n;
    if (head_ >= Capacity) head_ -= Capacity;
    size_ -= n;
  }

  void clear() {
    head_ = 0;
    size_ = 0;
  }

  [[nodiscard]] int size() const { return size_; }
  [[nodiscard]] bool empty() const { return size_ == 0; }
  [[nodiscard]] bool full() const { return size_ == Capacity; }
  [[nodiscard]] static constexpr int capacity() { return Capacity; }

  // The fields a warm-restart image keeps (calib/task/state_archive.hpp).
  template <class Io, class Self>
  static void state_fields(Io& io, Self& s) {
    io(s.storage_, s.head_, s.size_);
    io.require(s.head_ >= 0 && s.head_ < Capacity && s.size_ >= 0 && s.size_ <= Capacity);
  }

  // Contiguous view of the size() live elements, oldest first. Valid until the
  // next push_back / pop_front / clear.
  [[nodiscard]] const T* data() const { return storage_.data() + head_; }

  // i = 0 is the oldest element; i must be in [0, size()).
  [[nodiscard]] const T& operator[](int i) const { return data()[i]; }
  [[nodiscard]] const T& front() const { return data()[0]; }
  [[nodiscard]] const T& back() const { return data()[size_ - 1]; }

  // For time-ordered contents: drops the oldest elements but keeps the newest
  // one whose time is <= horizon (so that any time >= horizon that could be
  // bracketed before can still be bracketed). time_of(const T&) -> double.
  // Returns the number of elements removed.
  template <class TimeOf>
  int trim_keep_last_at_or_before(double horizon, TimeOf time_of) {
    int drop = 0;
    while (drop + 1 < size_ && time_of(data()[drop + 1]) <= horizon) ++drop;
    pop_front(drop);
    return drop;
  }

 private:
  std::array<T, 2 * static_cast<std::size_t>(Capacity)> storage_{};
  int head_{0};
  int size_{0};
};

}  // namespace calib
