#include "calib/ground/monte_carlo.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace calib::ground {

void run_variants(int runs, int threads, const std::function<void(std::uint64_t)>& fn,
                  const ProgressOptions& progress) {
  if (runs < 0) throw std::invalid_argument("runs must be >= 0");
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::min(threads, std::max(runs, 1));

  std::atomic<int> next{0};
  std::atomic<int> done{0};
  std::mutex mu;
  std::exception_ptr error;
  int error_variant = -1;
  const auto t0 = std::chrono::steady_clock::now();
  auto last_report = t0;

  auto worker = [&] {
    for (;;) {
      const int k = next.fetch_add(1);
      if (k >= runs) return;
      {
        std::lock_guard<std::mutex> lock(mu);
        if (error) return;
      }
      try {
        fn(static_cast<std::uint64_t>(k));
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) {
          error = std::current_exception();
          error_variant = k;
        }
        return;
      }
      const int d = done.fetch_add(1) + 1;
      if (progress.enabled) {
        std::lock_guard<std::mutex> lock(mu);
        const auto now = std::chrono::steady_clock::now();
        if (d == runs || now - last_report > std::chrono::seconds(2)) {
          last_report = now;
          const double el = std::chrono::duration<double>(now - t0).count();
          const double eta = d > 0 ? el / d * (runs - d) : 0.0;
          std::fprintf(stderr, "  %s: %d/%d (%.0f%%), %.1f s elapsed, ~%.0f s left\n", progress.label.c_str(), d,
                       runs, 100.0 * d / runs, el, eta);
        }
      }
    }
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < threads; ++i) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (error) {
    try {
      std::rethrow_exception(error);
    } catch (const std::exception& e) {
      throw std::runtime_error("variant " + std::to_string(error_variant) + ": " + e.what());
    }
  }
}

Statistics statistics(const std::vector<Vec3>& samples) {
  Statistics s;
  s.n = static_cast<int>(samples.size());
  if (s.n == 0) return s;
  for (const auto& v : samples) s.mean += v;
  s.mean /= s.n;
  if (s.n > 1) {
    Vec3 ss = Vec3::Zero();
    for (const auto& v : samples) ss += (v - s.mean).cwiseAbs2();
    s.std = (ss / (s.n - 1)).cwiseSqrt();
  }
  return s;
}

}  // namespace calib::ground
