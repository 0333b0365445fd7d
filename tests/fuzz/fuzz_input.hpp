#pragma once
// The byte reader of the fuzz harnesses: a fuzzer's input consumed as
// operations and values. Reads past the end give zeros, so every input is a
// complete program.
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace calib::fuzz {

class FuzzInput {
 public:
  FuzzInput(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}

  [[nodiscard]] bool empty() const { return n_ == 0; }

  std::uint8_t u8() {
    if (n_ == 0) return 0;
    --n_;
    return *p_++;
  }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v = (v << 8) | u8();
    return v;
  }
  // Any bit pattern: NaN, infinities, denormals included.
  double raw_double() {
    std::uint64_t bits = 0;
    for (int i = 0; i < 8; ++i) bits = (bits << 8) | u8();
    double v = 0.0;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  // A small signed step, (-128..127) * scale: perturbations near a realistic value.
  double step(double scale) { return static_cast<double>(static_cast<std::int8_t>(u8())) * scale; }
  // Copies the next bytes over an object (the rest stays as it was).
  void fill(void* object, std::size_t size) {
    const std::size_t k = size < n_ ? size : n_;
    std::memcpy(object, p_, k);
    p_ += k;
    n_ -= k;
  }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
};

}  // namespace calib::fuzz
