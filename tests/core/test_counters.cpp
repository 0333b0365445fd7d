// Every OnboardCounters field driven to a non-zero value, with the exact count
// the rules give: catalogue-slot recycling with more markers than slots (and
// WHICH marker loses its slot: the least recently used), and updates that hit
// the iteration cap.
#include <gtest/gtest.h>

#include <cmath>

#include "calib/core/onboard_calibrator.hpp"
#include "calib/core/rotations.hpp"
#include "synthetic.hpp"

using namespace calib;
using calib::synth::make_scene;

namespace {

OnboardConfig base_config(const synth::SyntheticScene& s) {
  OnboardConfig c;
  c.camera = s.camera;
  c.P0 = Mat3::Identity() * std::pow(2.0 * kRadPerDeg, 2);
  c.observer = FuzzyObserverParams{std::pow(0.01 * kRadPerArcsec, 2), 1.0, Vec3::Zero()};
  return c;
}

}  // namespace

// kMaxMarkerSlots + 1 marker ids, each observation a real sighting of the
// 16-marker scene (id 17 re-uses marker 0's geometry: another marker at the
// same place is still another catalogue error). The recycling counter tells,
// after each update, whether the id still had a slot: that identifies which
// marker the previous recycling evicted.
TEST(OnboardCounters, SlotRecyclingTakesTheLeastRecentlyUsedSlot) {
  static_assert(kMaxMarkerSlots == 16, "the sequence below is written for 16 slots");
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerArcmin * 10.0, 12, 50e3, 5e3, 16);
  OnboardConfig c = base_config(s);
  c.nuisance.catalogue_sigma_m = 0.58;
  OnboardCalibrator cal;
  ASSERT_EQ(cal.init(c), Status::kOk);
  std::uint32_t image = 1;
  auto see = [&](std::uint32_t id) {
    MarkerObservation o = synth::observation(s, static_cast<int>(image % 12), static_cast<int>((id - 1) % 16));
    o.image_id = image++;
    o.marker_id = id;
    EXPECT_EQ(cal.update(o), Status::kOk) << "id " << id;
    return cal.counters().marker_slots_recycled;
  };
  for (std::uint32_t id = 1; id <= 16; ++id) EXPECT_EQ(see(id), 0u) << "16 markers fit 16 slots";
  EXPECT_EQ(see(1), 0u);   // id 1 refreshed: id 2 is now the least recently used
  EXPECT_EQ(see(17), 1u);  // a 17th marker: one slot recycled ...
  EXPECT_EQ(see(1), 1u);   // ... not id 1's (recently used; "always slot 0" would have taken it)
  EXPECT_EQ(see(17), 1u);  // ... id 17 kept the slot it took (not "most recently used")
  EXPECT_EQ(see(2), 2u);   // ... it was id 2's: id 2 needs a slot again, and takes id 3's
  EXPECT_EQ(see(4), 2u);   // id 4 untouched
  EXPECT_EQ(see(3), 3u);   // id 3 was evicted by id 2
  EXPECT_EQ(cal.counters().accepted, 23u);
  EXPECT_EQ(cal.counters().rejected_total, 0u);

  // Without a catalogue sigma there are no slots and nothing is recycled.
  c.nuisance.catalogue_sigma_m = 0.0;
  c.nuisance.gps_sigma_m = 3.0;
  ASSERT_EQ(cal.init(c), Status::kOk);
  image = 1;
  for (std::uint32_t id = 1; id <= 20; ++id) EXPECT_EQ(see(id), 0u);
}

// A recycled slot starts a fresh, independent catalogue error. Run a: markers
// 1..16, then a 17th marker (recycling id 1's slot). Run b: the same
// observations, the last one reported as marker 1 again, so the filter rightly
// gives it marker 1's catalogue error. A slot taken over without renewal would
// make a exactly b; renewed, the two differ (by far more than rounding: the
// catalogue sigma, 30 m at 700 km, is 9 arcsec against 2 arcsec rows).
TEST(OnboardCounters, RecycledSlotForgetsTheOldMarkersCatalogueError) {
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerArcmin * 10.0, 12, 50e3, 5e3, 16);
  OnboardConfig c = base_config(s);
  c.observer.alpha = std::pow(2.0 * kRadPerArcsec, 2);
  c.nuisance.catalogue_sigma_m = 30.0;
  auto obs = [&](int image, int geometry, std::uint32_t id) {
    MarkerObservation o = synth::observation(s, image, geometry);
    o.image_id = static_cast<std::uint32_t>(image + 1);
    o.marker_id = id;
    return o;
  };
  // a: ids 1..16, then id 17 with marker 0's geometry (recycles id 1's slot).
  OnboardCalibrator a;
  ASSERT_EQ(a.init(c), Status::kOk);
  for (int m = 0; m < 16; ++m) ASSERT_EQ(a.update(obs(0, m, static_cast<std::uint32_t>(m + 1))), Status::kOk);
  ASSERT_EQ(a.update(obs(1, 0, 17)), Status::kOk);
  ASSERT_EQ(a.counters().marker_slots_recycled, 1u);
  // b: the same observations, but the 17th is reported under id 1: the filter
  // then takes it as a second sighting of marker 1, with the SAME catalogue error.
  OnboardCalibrator b;
  ASSERT_EQ(b.init(c), Status::kOk);
  for (int m = 0; m < 16; ++m) ASSERT_EQ(b.update(obs(0, m, static_cast<std::uint32_t>(m + 1))), Status::kOk);
  ASSERT_EQ(b.update(obs(1, 0, 1)), Status::kOk);
  ASSERT_EQ(b.counters().marker_slots_recycled, 0u);
  const double tr_a = a.covariance().trace();
  const double tr_b = b.covariance().trace();
  EXPECT_GT(std::abs(tr_a - tr_b), 1e-3 * tr_b) << tr_a << " vs " << tr_b;
}

TEST(OnboardCounters, UpdatesThatHitTheIterationCapAreCountedUnconverged) {
  // A 1-deg error: the first marker's iterated update moves ~1 deg, the second
  // pass still moves ~(1 deg)^2 ~ 3e-4 rad: with a cap of 2 it is unconverged.
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerDeg);
  OnboardConfig c = base_config(s);
  c.max_iterations = 2;
  c.iteration_tolerance_rad = 1e-11;
  OnboardCalibrator cal;
  ASSERT_EQ(cal.init(c), Status::kOk);
  ASSERT_EQ(cal.update(synth::observation(s, 0, 0)), Status::kOk);
  EXPECT_EQ(cal.counters().last_iterations, 2u);
  EXPECT_EQ(cal.counters().unconverged, 1u);

  // A tolerance every step meets: each update stops after one pass, none is unconverged.
  c.max_iterations = 6;
  c.iteration_tolerance_rad = 1.0;
  ASSERT_EQ(cal.init(c), Status::kOk);
  for (int i = 0; i < 12; ++i)
    for (int m = 0; m < 2; ++m) ASSERT_EQ(cal.update(synth::observation(s, i, m)), Status::kOk);
  EXPECT_EQ(cal.counters().accepted, 24u);
  EXPECT_EQ(cal.counters().last_iterations, 1u);
  EXPECT_EQ(cal.counters().unconverged, 0u);

  // A single pass is the plain (not iterated) update: never "unconverged".
  c.max_iterations = 1;
  c.iteration_tolerance_rad = 1e-11;
  ASSERT_EQ(cal.init(c), Status::kOk);
  for (int i = 0; i < 12; ++i) ASSERT_EQ(cal.update(synth::observation(s, i, 0)), Status::kOk);
  EXPECT_EQ(cal.counters().last_iterations, 1u);
  EXPECT_EQ(cal.counters().unconverged, 0u);

  // The default cap converges on every marker of the same pass.
  c.max_iterations = 6;
  ASSERT_EQ(cal.init(c), Status::kOk);
  for (int i = 0; i < 12; ++i)
    for (int m = 0; m < 2; ++m) ASSERT_EQ(cal.update(synth::observation(s, i, m)), Status::kOk);
  EXPECT_EQ(cal.counters().unconverged, 0u);
  EXPECT_GT(cal.counters().last_iterations, 0u);
  EXPECT_LT(cal.counters().last_iterations, 6u);
}

TEST(OnboardCounters, EveryRejectionIsCountedUnderItsStatus) {
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerArcmin * 10.0);
  OnboardCalibrator cal;
  EXPECT_EQ(cal.update(synth::observation(s, 0, 0)), Status::kNotInitialised);
  EXPECT_EQ(cal.counters().rejected[static_cast<int>(Status::kNotInitialised)], 1u);
  OnboardConfig c = base_config(s);
  c.observer.alpha = std::pow(1.0 * kRadPerArcsec, 2);  // noise-free rows pass a 25 gate with room
  c.gate_nis = 25.0;
  ASSERT_EQ(cal.init(c), Status::kOk);  // init resets the counters
  EXPECT_EQ(cal.counters().rejected_total, 0u);
  MarkerObservation o = synth::observation(s, 0, 0);
  o.x_m = 0.5;
  EXPECT_EQ(cal.update(o), Status::kOffFocalPlane);
  o = synth::observation(s, 0, 0);
  o.r_J = o.R_J;
  EXPECT_EQ(cal.update(o), Status::kZeroVector);
  o = synth::observation(s, 0, 0);
  o.R_J(1) = INFINITY;
  EXPECT_EQ(cal.update(o), Status::kNonFinite);
  o = synth::observation(s, 0, 0);
  o.C_JE = o.C_JE * 1.001;
  EXPECT_EQ(cal.update(o), Status::kBadParameter);
  for (int i = 0; i < 4; ++i) ASSERT_EQ(cal.update(synth::observation(s, i, i % 2)), Status::kOk);
  o = synth::observation(s, 5, 0);
  o.r_J += Vec3(0.0, 5000.0, 0.0);
  EXPECT_EQ(cal.update(o), Status::kInnovationGate);
  const OnboardCounters& k = cal.counters();
  for (const Status st : {Status::kOffFocalPlane, Status::kZeroVector, Status::kNonFinite, Status::kBadParameter,
                          Status::kInnovationGate}) {
    EXPECT_EQ(k.rejected[static_cast<int>(st)], 1u) << to_string(st);
  }
  EXPECT_EQ(k.rejected_total, 5u);
  EXPECT_EQ(k.accepted, 4u);
}

// The innovation gate at its natural size: markers whose centroids carry
// exactly the noise alpha describes are consistent, so a gate at the 95 %
// point of chi-square(2) (5.991) refuses 5 % of them. Over n updates the
// refused fraction has standard deviation sqrt(0.05 * 0.95 / n) (binomial);
// asserted within 3.5 of it. (A gate whose S under- or over-counts alpha by
// a factor 2 refuses 22 % or 0.25 %.)
TEST(OnboardCounters, GateRefusesTheChiSquareFractionOfConsistentMarkers) {
  const auto s = make_scene(Vec3(1.0, -0.7, 1.5) * kRadPerArcmin * 10.0, 12, 50e3, 5e3, 16);
  OnboardConfig c = base_config(s);
  const double sigma_rad = 2.0 * kRadPerArcsec;
  c.observer.alpha = sigma_rad * sigma_rad;
  c.gate_nis = 5.991;
  OnboardCalibrator cal;
  ASSERT_EQ(cal.init(c), Status::kOk);
  // A centroid error of sigma * f per axis is an error of sigma (rad) of e_K
  // in the tangent plane (to 3e-4 relative at the detector's edge).
  const double sigma_m = sigma_rad * s.camera.focal_length_m;
  sim::Rng rng(2024);
  int n = 0, refused = 0;
  for (int round = 0; round < 10; ++round) {
    for (int i = 0; i < 12; ++i) {
      for (int m = 0; m < 16; ++m) {
        MarkerObservation o = synth::observation(s, i, m);
        o.x_m += rng.normal(sigma_m);
        o.y_m += rng.normal(sigma_m);
        const Status st = cal.update(o);
        ASSERT_TRUE(st == Status::kOk || st == Status::kInnovationGate) << to_string(st);
        ++n;
        if (st == Status::kInnovationGate) ++refused;
      }
    }
  }
  const double p = 0.05;
  const double fraction = static_cast<double>(refused) / n;
  EXPECT_NEAR(fraction, p, 3.5 * std::sqrt(p * (1.0 - p) / n)) << refused << " of " << n;
  EXPECT_EQ(cal.counters().rejected[static_cast<int>(Status::kInnovationGate)], static_cast<std::uint32_t>(refused));
  EXPECT_EQ(cal.counters().accepted, static_cast<std::uint32_t>(n - refused));
}
