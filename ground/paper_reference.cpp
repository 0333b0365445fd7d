#include "calib/ground/paper_reference.hpp"

#include "calib/ground/estimators.hpp"

namespace calib::ground {

namespace {
// The paper's method names are ours (estimator_name: a name no estimator has does not compile).
constexpr const char* kUnknownLsq = estimator_name(kUnknownMarkerEstimators, "lsq_once");
constexpr const char* kUnknownObserver = estimator_name(kUnknownMarkerEstimators, "paper_observer");
constexpr const char* kKnownLsq = estimator_name(kKnownMarkerEstimators, "lsq_once");
constexpr const char* kKnownObserver = estimator_name(kKnownMarkerEstimators, "paper_observer");

struct Entry {
  int table;
  const char* method;
  int n_st;
  double m[3];
  double s[3];
};

constexpr Entry kPaper[] = {
    {1, kUnknownLsq, 1, {2.1, 0.5, 1.3}, {17.2, 7.9, 34.1}},
    {1, kUnknownLsq, 3, {1.2, -0.8, 6.3}, {12.0, 5.5, 26.1}},
    {1, kUnknownObserver, 1, {2.9, -0.3, 5.9}, {13.9, 6.0, 55.1}},
    {1, kUnknownObserver, 3, {1.6, -0.3, 8.0}, {11.6, 4.4, 55.9}},
    {2, kUnknownLsq, 1, {-3.6, -2.4, 6.8}, {16.2, 33.4, 60.0}},
    {2, kUnknownLsq, 3, {-1.1, -3.9, 3.2}, {11.5, 23.7, 42.1}},
    {2, kUnknownObserver, 1, {-4.1, -3.4, 9.2}, {13.6, 22.8, 51.8}},
    {2, kUnknownObserver, 3, {-1.2, -3.6, 4.7}, {10.6, 18.6, 41.3}},
    {3, kKnownLsq, 1, {0.3, -0.1, 2.1}, {1.9, 1.8, 22.3}},
    {3, kKnownLsq, 3, {0.2, 0.0, 2.0}, {1.8, 1.6, 22.0}},
    {3, kKnownObserver, 1, {0.2, -0.1, 0.3}, {1.5, 1.5, 43.9}},
    {3, kKnownObserver, 3, {0.0, -0.1, 1.1}, {1.2, 1.4, 42.8}},
    {4, kKnownLsq, 1, {-2.6, 0.4, -0.9}, {11.5, 9.9, 10.4}},
    {4, kKnownLsq, 3, {-2.3, -0.5, 1.2}, {11.4, 9.6, 10.4}},
    {4, kKnownObserver, 1, {-2.3, -0.3, -1.3}, {10.8, 9.4, 10.1}},
    {4, kKnownObserver, 3, {-2.1, 0.4, -1.6}, {10.6, 8.9, 10.1}},
    {5, kKnownLsq, 1, {5.5, 1.3, 3.4}, {41.6, 36.0, 39.1}},
    {5, kKnownLsq, 3, {5.4, 1.3, 3.3}, {41.7, 35.9, 39.0}},
    {5, kKnownObserver, 1, {0.2, -0.1, 20.6}, {2.9, 2.5, 154.3}},
    {5, kKnownObserver, 3, {0.0, 0.0, 18.6}, {2.9, 2.1, 150.2}},
};
}  // namespace

std::optional<PaperRow> paper_row(int table, const std::string& method, int n_st) {
  for (const auto& e : kPaper) {
    if (e.table == table && method == e.method && e.n_st == n_st) {
      return PaperRow{Vec3(e.m[0], e.m[1], e.m[2]), Vec3(e.s[0], e.s[1], e.s[2])};
    }
  }
  return std::nullopt;
}

}  // namespace calib::ground
