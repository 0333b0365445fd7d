#pragma once
// `calib-ground campaign` (docs/tracking.md): Monte Carlo of a multi-day
// scenario whose misalignment moves ([misalignment.motion]), every method's
// tracking error at each image against the truth theta(t):
//   constant     the flight filter as today (theta constant)
//   W=w          the same with the paper's fuzzy inflation W = (w, w, w)
//   rw=s         the flight filter with the random-walk time update, s arcsec/sqrt(h)
//   h=s[+rw=q][+rate=r]  the flight filter with the harmonic states (two harmonics
//                at the orbital period, prior sigma s arcsec), optionally a random
//                walk q arcsec/sqrt(h) and rate states of prior sigma r arcsec/day
//   smoother     the ground KF + RTS smoother at the true model (the floor)
//   fit          the ground batch fit of the time model (the smoother with q = 0)
//   kf causal    (--kf) the smoother's forward pass, the Kalman filter at the true
//                model: the best a causal filter can do, printed last
// Per method and axis: the RMS of rot_log(C_true(t) C_hat(t)^T) over every
// image of every run, the mean NEES (3 dof: 3 when consistent), the ratio to
// the smoother's RMS; the same over the second half of the campaign only,
// labelled "after convergence".
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "calib/core/time_model.hpp"
#include "calib/core/types.hpp"
#include "calib/ground/tracking_score.hpp"
#include "calib/sim/config.hpp"

namespace calib::ground {

struct TrackingCampaignOptions {
  int runs{2};
  std::uint64_t seed{1};
  std::vector<double> w{1e-3, 1e-2};                 // W values of the paper's inflation tried
  std::vector<double> rw_arcsec_per_sqrt_hour{};     // random-walk tunings tried; empty = the truth's (or 1 if none)
  std::vector<double> harmonic_sigma_arcsec{};       // harmonic-state filters tried (prior sigma); empty = none
  std::vector<double> harmonic_rw_arcsec_per_sqrt_hour{0.0};  // each combined with these random walks
  std::vector<double> harmonic_rate_sigma_arcsec_per_day{0.0};  // and these rate priors (0 = no rate state)
  bool causal_floor{false};                          // add the row of the smoother's forward pass
};

struct TrackingMethodResult {
  std::string name;
  TrackingStats all;
  TrackingStats late;  // images after the campaign's midpoint
};

struct TrackingCampaignResult {
  std::string scenario;
  int runs{0};
  int images_per_run{0};
  double span_days{0.0};
  std::vector<TrackingMethodResult> methods;  // smoother first
  // Run 0: the thermal signature the ground fit recovers, with sigmas, beside the truth.
  TimeModel model{};
  TimeModelCoefficients fit{TimeModelCoefficients::Zero()};
  TimeModelCoefficients fit_sigma{TimeModelCoefficients::Zero()};
  TimeModelCoefficients truth{TimeModelCoefficients::Zero()};
  double wall_s{0.0};
};

// `track_csv`: run 0's theta_hat(t) and sigma of every method beside the truth (empty = not written).
TrackingCampaignResult run_tracking_campaign(const sim::ScenarioConfig& cfg, const TrackingCampaignOptions& opt,
                                             const std::string& track_csv);
void print_tracking_campaign(std::ostream& os, const TrackingCampaignResult& r);

class TrackingCampaignCommand {
 public:
  explicit TrackingCampaignCommand(CLI::App& app);
  [[nodiscard]] bool parsed() const { return sub_ != nullptr && sub_->parsed(); }
  int run();

 private:
  CLI::App* sub_{nullptr};
  std::string scenario_;
  std::string out_;
  TrackingCampaignOptions opt_;
  CLI::Option* seed_option_{nullptr};
  CLI::Option* runs_option_{nullptr};
};

}  // namespace calib::ground
