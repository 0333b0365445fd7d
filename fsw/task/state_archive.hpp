#pragma once
// The task's state as a flat byte image, for warm restart (docs/reliability.md
// "Warm restart").
//
// Every class that holds state lists its fields once, in a static member
//   template <class Io, class Self> static void state_fields(Io& io, Self& s) { io(s.a_, s.b_); }
// that serves both directions: StateWriter (Self const) copies the fields out,
// StateReader (Self mutable) copies them back, in the same order. Fields are
// written without padding, so the image depends only on the values; every
// array is written whole, so its size depends only on the capacities. The
// reader refuses an image of another size, and a class whose fields are
// indices checks them with io.require() so a forged image cannot put an
// index out of its array.
//
// No heap, no exceptions: flight code (calib_task).
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <tuple>
#include <type_traits>

#include "calib/core/types.hpp"

namespace calib {

namespace state_detail {
template <class T>
struct IsStdArray : std::false_type {};
template <class T, std::size_t N>
struct IsStdArray<std::array<T, N>> : std::true_type {};
template <class T>
struct IsTuple : std::false_type {};
template <class... T>
struct IsTuple<std::tuple<T...>> : std::true_type {};

template <class U>
concept EigenPlainObject = std::is_base_of_v<Eigen::PlainObjectBase<U>, U>;
template <class U>
concept EigenQuaternion = requires { typename U::Scalar; } && std::is_same_v<U, Eigen::Quaternion<typename U::Scalar>>;
}  // namespace state_detail

// One field (or a whole state object) through io, dispatched on its type.
template <class Io, class T>
void visit_state(Io& io, T& v) {
  using U = std::remove_cv_t<T>;
  if constexpr (std::is_same_v<U, bool>) {
    io.flag(v);
  } else if constexpr (std::is_arithmetic_v<U> || std::is_enum_v<U>) {
    io.bytes(&v, sizeof v);
  } else if constexpr (std::is_array_v<U> || state_detail::IsStdArray<U>::value) {
    for (auto& e : v) visit_state(io, e);
  } else if constexpr (state_detail::IsTuple<U>::value) {
    std::apply([&](auto&... e) { (visit_state(io, e), ...); }, v);
  } else if constexpr (state_detail::EigenPlainObject<U>) {
    static_assert(U::SizeAtCompileTime > 0, "only fixed-size Eigen objects are state");
    io.bytes(v.data(), sizeof(typename U::Scalar) * static_cast<std::size_t>(U::SizeAtCompileTime));
  } else if constexpr (state_detail::EigenQuaternion<U>) {
    visit_state(io, v.coeffs());
  } else {
    U::state_fields(io, v);
  }
}

// Copies the fields out. size() counts the bytes even without a buffer (a
// null `out` measures an image).
class StateWriter {
 public:
  StateWriter(std::uint8_t* out, std::size_t capacity) : out_(out), capacity_(capacity) {}

  template <class... T>
  void operator()(const T&... v) {
    (visit_state(*this, v), ...);
  }
  void bytes(const void* p, std::size_t n) {
    if (out_ != nullptr && n_ + n <= capacity_) std::memcpy(out_ + n_, p, n);
    if (n_ + n > capacity_) overflow_ = true;
    n_ += n;
  }
  void flag(const bool& b) {
    const std::uint8_t v = b ? 1 : 0;
    bytes(&v, 1);
  }
  void require(bool) {}

  [[nodiscard]] std::size_t size() const { return n_; }
  [[nodiscard]] bool ok() const { return out_ != nullptr && !overflow_; }

 private:
  std::uint8_t* out_;
  std::size_t capacity_;
  std::size_t n_{0};
  bool overflow_{false};
};

// Copies the fields back. ok() is false when the image ran out, a flag was
// not 0 or 1, or a require() failed: the object's state is then meaningless
// and must be reset by the caller.
class StateReader {
 public:
  StateReader(const std::uint8_t* in, std::size_t size) : in_(in), size_(size) {}

  template <class... T>
  void operator()(T&... v) {
    (visit_state(*this, v), ...);
  }
  void bytes(void* p, std::size_t n) {
    if (in_ == nullptr || n_ + n > size_) {
      valid_ = false;
      return;
    }
    std::memcpy(p, in_ + n_, n);
    n_ += n;
  }
  void flag(bool& b) {
    std::uint8_t v = 0;
    bytes(&v, 1);
    if (v > 1) valid_ = false;
    b = v == 1;
  }
  void require(bool condition) { valid_ = valid_ && condition; }

  // Every byte used, none missing, every check passed.
  [[nodiscard]] bool ok() const { return valid_ && n_ == size_; }

 private:
  const std::uint8_t* in_;
  std::size_t size_;
  std::size_t n_{0};
  bool valid_{true};
};

}  // namespace calib
