#pragma once
// Every parameter of a simulated experiment, in SI units inside the program
// (the TOML keys carry their own units, see scenario.hpp and README.md).
// Default values are the paper's known-marker case (Table 3), so a test can
// build a scenario in code and change only what it cares about.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "calib/core/earth_orientation.hpp"
#include "calib/core/types.hpp"
#include "calib/sim/fault_config.hpp"

namespace calib::sim {

// Where J2 takes Earth's pole from.
enum class PoleModel { kItrsAtEpoch, kGcrsZ };

struct OrbitConfig {
  double altitude_m{670e3};               // above the WGS-84 equatorial radius, circular
  double inclination_rad{98.0 * kRadPerDeg};
  double raan_rad{247.5 * kRadPerDeg};    // from GCRS x projected on the equator of `pole`
  double arg_latitude_rad{0.0};           // at the epoch
  double step_s{2.0};                     // RK4 step (see orbit.hpp for the error)
  PoleModel pole{PoleModel::kItrsAtEpoch};
};

struct AreaConfig {
  std::string name;
  double cross_track_m{0.0};              // > 0: right of the ground track, looking along it
  int revolution{0};                      // revolution counted from the epoch
  double arg_latitude_rad{140.0 * kRadPerDeg};  // where on that revolution the area is
  std::optional<double> pass_time_s;      // overrides revolution/arg_latitude
};

struct MarkerConfig {
  int grid_size{4};                       // markers per side
  double grid_side_m{5e3};                // side of the square; spacing side/(n-1)
  std::vector<int> reported;              // local numbers k whose centroids the camera reports
  std::vector<int> for_calibration{1, 16};
};

struct ImagingConfig {
  int images_per_pass{12};
  double interval_s{7.0};
  int gap_after_image{6};                 // extra gap between this image and the next
  double extra_gap_s{18.0};
  double yaw_rad{0.0};                    // images 1..gap_after_image at +yaw, the rest at -yaw
  double pointing_sigma_m{10.0};          // ground aim error per horizontal axis
  double exposure_grid_s{0.5};            // first exposure rounded to this grid
};

struct CameraConfig {
  double focal_length_m{6.0};             // true f
  double half_width_x_m{0.1};
  double half_width_y_m{0.1};
  double focal_length_rel_sigma{0.0025};  // f* = f (1 + N(0, this))
  double reading_error_halfwidth_m{9e-6}; // centroid error U(-h, h) per coordinate
  Vec3 C_EK_model_rotation{Vec3::Zero()}; // C*_EK = rot_exp(this), rad
};

// [misalignment.motion], optional (docs/tracking.md): theta(t) = theta0 +
// rate t + the first and second harmonic of `period` + a random walk, t from
// the epoch, theta0 the draw of sigma_theta. All zero = constant, as the paper.
struct MotionConfig {
  Vec3 rate_rad_per_s{Vec3::Zero()};           // key rate_arcsec_per_day
  double period_s{0.0};                        // key period_s; 0 = the circular orbit's Kepler period
  Vec3 amplitude1_rad{Vec3::Zero()};           // keys harmonic1_amplitude_arcsec, harmonic1_phase_deg
  Vec3 phase1_rad{Vec3::Zero()};
  Vec3 amplitude2_rad{Vec3::Zero()};           // keys harmonic2_amplitude_arcsec, harmonic2_phase_deg
  Vec3 phase2_rad{Vec3::Zero()};
  Vec3 random_walk_rad2_per_s{Vec3::Zero()};   // key random_walk_arcsec_per_sqrt_hour (its square per s)
  double random_walk_step_s{10.0};             // knots of the walk, linear in between

  [[nodiscard]] bool enabled() const {
    return rate_rad_per_s.squaredNorm() + amplitude1_rad.squaredNorm() + amplitude2_rad.squaredNorm() +
               random_walk_rad2_per_s.squaredNorm() > 0.0;
  }
};

struct MisalignmentConfig {
  double sigma_theta_rad{10.0 * kRadPerArcmin};  // per axis
  MotionConfig motion{};
};

// [campaign], optional: every [[area]] repeated on `revolutions` successive
// revolutions (area "A" on revolution r + i is "A.i", a fresh marker grid under
// that revolution's track), so a few [[area]] entries at different arguments of
// latitude give several passes per orbit for days. 0 = the areas as listed.
struct CampaignConfig {
  int revolutions{0};
};

struct StarTrackerConfig {
  int count{1};                           // 1..16 trackers, same timestamps
  double rate_hz{4.0};
  Vec3 sigma_rad{Vec3(5, 5, 12) * kRadPerArcsec};  // about E axes 1, 2, 3
  double margin_s{5.0};                   // samples from first exposure - margin to last + margin
};

struct GpsConfig {
  double rate_hz{2.0};
  double position_sigma_m{3.0};           // per axis, J
  double velocity_sigma_m_per_s{0.05};
  double margin_s{5.0};
};

struct CatalogueConfig {
  bool enabled{true};
  std::vector<int> markers{1, 16};        // local numbers k catalogued in every area
  double sigma_per_axis_m{0.57735026918962576};  // 1 m RMS in 3-D
};

struct ReferencingConfig {
  std::string area{"B"};                  // area re-imaged for geo-referencing
  int object{7};                          // local number of the object to locate
};

// The file a scenario was read from, for the provenance of every report.
struct ScenarioSource {
  std::string file;    // as given to load_scenario; empty if parsed from text
  std::string sha256;  // SHA-256 of the file's bytes, hex (calib/sim/digest.hpp); empty if parsed from text
};

struct ScenarioConfig {
  std::string name{"default"};
  std::uint64_t seed{1};
  int runs{100};
  EarthOrientationParams eop{};
  OrbitConfig orbit{};
  std::vector<AreaConfig> areas{{"A", 0.0, 0, 140.0 * kRadPerDeg, {}},
                                {"B", 100e3, 1, 140.0 * kRadPerDeg, {}},
                                {"C", 300e3, 2, 140.0 * kRadPerDeg, {}}};
  MarkerConfig markers{};
  ImagingConfig imaging{};
  CameraConfig camera{};
  MisalignmentConfig misalignment{};
  CampaignConfig campaign{};  // expanded into `areas` by the scenario reader
  StarTrackerConfig star_tracker{};
  GpsConfig gps{};
  CatalogueConfig catalogue{};
  ReferencingConfig referencing{};
  FaultConfig faults{};     // [faults], optional: all off when absent (sim/fault_config.hpp)
  ScenarioSource source{};  // set by load_scenario; not a simulation setting

  ScenarioConfig();  // fills markers.reported with 1..16

  // Throws std::invalid_argument naming the offending field (with the TOML key
  // spelling) for any value outside its domain.
  void validate() const;
};

// The paper's noise-free limit of a scenario: every sigma and reading error 0,
// theta 0 (geometry unchanged). Used by tests and for debugging estimators.
ScenarioConfig noise_free(ScenarioConfig cfg);

}  // namespace calib::sim
