#include "calib/ground/tracking_campaign.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <stdexcept>

#include "calib/core/rotations.hpp"
#include "calib/ground/calibration_data.hpp"
#include "calib/ground/onboard_replay.hpp"
#include "calib/ground/plot.hpp"
#include "calib/ground/provenance.hpp"
#include "calib/ground/report.hpp"
#include "calib/ground/tracking_smoother.hpp"
#include "calib/sim/motion.hpp"
#include "calib/sim/scenario.hpp"
#include "calib/sim/sensor_noise.hpp"
#include "calib/sim/simulator.hpp"
#include "calib/task/onboard_tuning.hpp"

namespace calib::ground {

namespace {

Vec3 true_theta(const sim::VariantData& v, double t_s) {
  return v.truth.moving ? v.truth.motion.theta(t_s) : v.truth.theta;
}

// One method's estimate at each image: (t, theta_hat, P).
using Track = std::vector<TrackedTheta>;

void score(const sim::VariantData& v, const Track& track, double t_mid, TrackingMethodResult& out) {
  add_tracking_errors(
      track, v.C_EK_model, [&](const TrackedTheta& e) { return std::optional<Vec3>(true_theta(v, e.t_s)); }, out.all,
      &out.late, t_mid);
}

Track onboard_track(const sim::VariantData& v, const OnboardConfig& onboard, const SensorNoise& noise) {
  const ReplayResult r = replay_task(v, task_config_for(v, onboard, noise), true);
  Track t;
  for (const CalibrationEstimate& e : r.history) {
    if (e.accepted == 0) continue;  // the prior, before any marker
    t.push_back(TrackedTheta{e.t_s, 0, e.theta_hat, e.P});
  }
  return t;
}

struct Method {
  std::string name;
  OnboardConfig onboard;  // unused by the ground methods
};

std::string number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

// The harmonic-state filters: two harmonics at the orbital period (the time
// model's t_ref 0, as the smoother's), each prior sigma with each random walk and rate prior.
void harmonic_methods(const TrackingCampaignOptions& opt, const OnboardConfig& base, double period_s,
                      std::vector<Method>& m) {
  for (const double s : opt.harmonic_sigma_arcsec) {
    for (const double q : opt.harmonic_rw_arcsec_per_sqrt_hour) {
      for (const double rate : opt.harmonic_rate_sigma_arcsec_per_day) {
        OnboardConfig c = base;
        c.motion = MotionModel{period_s, 0.0, 2, s * kRadPerArcsec, rate * kRadPerArcsec / 86400.0};
        const double r = q * kRadPerArcsec;
        c.theta_random_walk = Vec3::Constant(r * r / 3600.0);
        std::string name = "h=" + number(s);
        if (q > 0.0) name += "+rw=" + number(q);
        if (rate > 0.0) name += "+rate=" + number(rate);
        m.push_back({name, c});
      }
    }
  }
}

std::vector<Method> onboard_methods(const sim::ScenarioConfig& cfg, const TrackingCampaignOptions& opt,
                                    const sim::VariantData& v) {
  const SensorNoise noise = sensor_noise(cfg);
  const OnboardConfig base = make_onboard_config(noise, v.camera_model, v.C_EK_model);
  std::vector<Method> m{{"constant", base}};
  for (const double w : opt.w) {
    OnboardConfig c = base;
    c.observer.W = Vec3::Constant(w);
    m.push_back({"W=" + number(w), c});
  }
  std::vector<double> rw = opt.rw_arcsec_per_sqrt_hour;
  if (rw.empty()) {
    const Vec3 q = cfg.misalignment.motion.random_walk_rad2_per_s;
    rw.push_back(q.maxCoeff() > 0.0 ? std::sqrt(q.maxCoeff() * 3600.0) / kRadPerArcsec : 1.0);
  }
  for (const double s : rw) {
    OnboardConfig c = base;
    const double r = s * kRadPerArcsec;
    c.theta_random_walk = Vec3::Constant(r * r / 3600.0);
    m.push_back({"rw=" + number(s), c});
  }
  harmonic_methods(opt, base, sim::motion_period_s(cfg), m);
  return m;
}

}  // namespace

TrackingCampaignResult run_tracking_campaign(const sim::ScenarioConfig& cfg, const TrackingCampaignOptions& opt,
                                             const std::string& track_csv) {
  const auto t0 = std::chrono::steady_clock::now();
  const sim::Simulator simulator(cfg);
  TrackingCampaignResult r;
  r.scenario = cfg.name;
  r.runs = opt.runs;
  TrackingModel model;
  model.time = TimeModel{sim::motion_period_s(cfg), 0.0};
  model.random_walk_rad2_per_s = cfg.misalignment.motion.random_walk_rad2_per_s;
  model.noise = sensor_noise(cfg);
  r.model = model.time;
  TrackingModel fit_model = model;
  fit_model.random_walk_rad2_per_s.setZero();
  // The smoother at the true model: the terms the truth has (the constant always).
  const sim::MotionConfig& mc = cfg.misalignment.motion;
  model.terms = {true, mc.rate_rad_per_s.squaredNorm() > 0.0, mc.amplitude1_rad.squaredNorm() > 0.0,
                 mc.amplitude1_rad.squaredNorm() > 0.0, mc.amplitude2_rad.squaredNorm() > 0.0,
                 mc.amplitude2_rad.squaredNorm() > 0.0};
  for (int k = 0; k < opt.runs; ++k) {
    const sim::VariantData v = simulator.run_variant(opt.seed, static_cast<std::uint64_t>(k));
    const CalibrationData d = assemble(v);
    if (d.images.empty()) throw std::runtime_error("campaign: a variant has no image");
    const double t_mid = 0.5 * (d.images.front().t_s + d.images.back().t_s);
    const std::vector<Method> methods = onboard_methods(cfg, opt, v);
    std::vector<std::string> names{"smoother", "fit"};
    for (const Method& m : methods) names.push_back(m.name);
    if (opt.causal_floor) names.push_back("kf causal");
    if (r.methods.empty()) {
      for (const std::string& n : names) r.methods.push_back(TrackingMethodResult{n, {}, {}});
    }
    std::vector<Track> tracks;
    const TrackingFit smooth = smooth_campaign(d, model);
    const TrackingFit fit = smooth_campaign(d, fit_model);
    tracks.push_back(smooth.smoothed);
    tracks.push_back(fit.smoothed);
    for (const Method& m : methods) tracks.push_back(onboard_track(v, m.onboard, model.noise));
    if (opt.causal_floor) tracks.push_back(smooth.filtered);
    for (std::size_t i = 0; i < tracks.size(); ++i) score(v, tracks[i], t_mid, r.methods[i]);
    if (k == 0) {
      r.images_per_run = static_cast<int>(d.images.size());
      r.span_days = (d.images.back().t_s - d.images.front().t_s) / 86400.0;
      r.fit = fit.coefficients;
      r.fit_sigma = fit.coefficient_covariance.diagonal().cwiseSqrt();
      r.truth = v.truth.moving ? v.truth.motion.coefficients() : TimeModelCoefficients::Zero();
      if (!v.truth.moving) r.truth.head<3>() = v.truth.theta;
      if (!track_csv.empty()) {
        write_track_csv(track_csv, names, tracks,
                        [&](const TrackedTheta& e) { return std::optional<Vec3>(true_theta(v, e.t_s)); },
                        csv_comments(provenance(cfg.source)));
      }
    }
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

void print_tracking_campaign(std::ostream& os, const TrackingCampaignResult& r) {
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "Campaign %s: %d runs, %d images per run over %.2f days, harmonic period %.1f s, %.1f s wall\n",
                r.scenario.c_str(), r.runs, r.images_per_run, r.span_days, r.model.period_s, r.wall_s);
  os << buf;
  os << "tracking error rot_log(C_true(t) C_hat(t)^T) at every image of every run, arcsec; NEES: mean over images (3 "
        "= consistent); x floor: RMS / the smoother's, per axis\n";
  os << "method          |  RMS1    RMS2    RMS3  |  NEES  | x floor 1  2  3    || after convergence (2nd half): "
        "RMS1  RMS2  RMS3  NEES  x floor 1 2 3\n";
  const TrackingMethodResult& floor = r.methods.front();
  for (const TrackingMethodResult& m : r.methods) {
    const Vec3 a = m.all.rms_arcsec(), l = m.late.rms_arcsec();
    const Vec3 fa = a.cwiseQuotient(floor.all.rms_arcsec()), fl = l.cwiseQuotient(floor.late.rms_arcsec());
    std::snprintf(buf, sizeof buf,
                  "%-15s | %7.3f %7.3f %7.3f | %6.2f | %5.2f %5.2f %5.2f || %7.3f %7.3f %7.3f %6.2f  %5.2f %5.2f %5.2f\n",
                  m.name.c_str(), a(0), a(1), a(2), m.all.nees(), fa(0), fa(1), fa(2), l(0), l(1), l(2), m.late.nees(),
                  fl(0), fl(1), fl(2));
    os << buf;
  }
  os << "ground fit of the time model, run 0 (theta(t) = c0 + c1 t + c2 cos wt + c3 sin wt + c4 cos 2wt + c5 sin 2wt; "
        "arcsec, c1 in arcsec/day): fit +- sigma (truth)\n";
  const char* term[] = {"c0 constant", "c1 rate", "c2 cos 1", "c3 sin 1", "c4 cos 2", "c5 sin 2"};
  for (int k = 0; k < kTimeModelTerms; ++k) {
    const double scale = (k == 1 ? 86400.0 : 1.0) / kRadPerArcsec;
    os << "  " << term[k] << ":";
    for (int i = 0; i < 3; ++i) {
      const int j = 3 * k + i;
      std::snprintf(buf, sizeof buf, "  %10.3f +- %6.3f (%10.3f)", r.fit(j) * scale, r.fit_sigma(j) * scale,
                    r.truth(j) * scale);
      os << buf;
    }
    os << "\n";
  }
}

TrackingCampaignCommand::TrackingCampaignCommand(CLI::App& app) {
  sub_ = app.add_subcommand("campaign",
                            "Tracking a moving misalignment over a multi-day campaign: every onboard method against "
                            "the ground smoother (docs/tracking.md)");
  sub_->add_option("--scenario", scenario_, "Scenario TOML file (with [misalignment.motion] and [campaign])")
      ->required()
      ->check(CLI::ExistingFile);
  runs_option_ = sub_->add_option("--runs", opt_.runs, "Monte Carlo runs")->check(CLI::Range(1, 10000))->capture_default_str();
  seed_option_ = sub_->add_option("--seed", opt_.seed, "Random seed (default: the scenario's)");
  sub_->add_option("--w", opt_.w, "W values of the paper's inflation to try")->capture_default_str();
  sub_->add_option("--rw", opt_.rw_arcsec_per_sqrt_hour,
                   "Random-walk tunings of the onboard filter to try, arcsec/sqrt(hour) (default: the truth's)");
  sub_->add_option("--harmonic", opt_.harmonic_sigma_arcsec,
                   "Harmonic-state filters to try: prior sigma of each harmonic coefficient, arcsec (two harmonics at "
                   "the orbital period; default: none)")
      ->check(CLI::PositiveNumber);
  sub_->add_option("--harmonic-rw", opt_.harmonic_rw_arcsec_per_sqrt_hour,
                   "Random walks combined with each --harmonic filter, arcsec/sqrt(hour)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub_->add_option("--harmonic-rate", opt_.harmonic_rate_sigma_arcsec_per_day,
                   "Rate states for each --harmonic filter: prior sigma, arcsec/day (0 = no rate state)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub_->add_flag("--kf", opt_.causal_floor,
                 "Also print the smoother's forward pass (the Kalman filter at the true model, the best causal "
                 "estimate) as the last row 'kf causal'");
  sub_->add_option("--out", out_,
                   "Output folder: campaign.txt, and of run 0 track.csv, track.png (first 0.25 day), track_all.png "
                   "(default: none)");
  // After the exit codes the subcommand inherited from calib-ground's footer.
  sub_->footer(sub_->get_footer() +
               "\nThe plots show the constant filter, the last --rw tuning, the last --harmonic filter and the "
               "smoother; list the tuning to plot last.");
}

int TrackingCampaignCommand::run() {
  const sim::ScenarioConfig cfg = sim::load_scenario(scenario_);
  if (seed_option_->count() == 0) opt_.seed = cfg.seed;
  std::string track;
  if (!out_.empty()) {
    std::filesystem::create_directories(out_);
    track = out_ + "/" + kTrackCsv;
  }
  const TrackingCampaignResult r = run_tracking_campaign(cfg, opt_, track);
  print_tracking_campaign(std::cout, r);
  if (!out_.empty()) {
    std::ofstream txt(out_ + "/campaign.txt");
    print_tracking_campaign(txt, r);
    // Blocks: 0 smoother, 1 fit, 2 constant, ..., the random-walk tunings, the harmonic filters.
    int last_rw = 2, last_harmonic = -1;
    for (int i = 0; i < static_cast<int>(r.methods.size()); ++i) {
      if (r.methods[i].name.rfind("rw=", 0) == 0) last_rw = i;
      if (r.methods[i].name.rfind("h=", 0) == 0) last_harmonic = i;
    }
    // The first quarter day (about four orbits) and the whole campaign.
    std::vector<std::pair<int, std::string>> shown{{2, r.methods[2].name}, {last_rw, r.methods[last_rw].name}};
    if (last_harmonic >= 0) shown.emplace_back(last_harmonic, r.methods[last_harmonic].name);
    shown.emplace_back(0, "smoother");
    const std::string what = "theta_hat(t) and +-3 sigma against the truth, run 0 of " + r.scenario;
    write_tracking_plot(track, out_ + "/" + kTrackPng, what + ", first 0.25 day", shown, 0.0, 0.25);
    write_tracking_plot(track, out_ + "/track_all.png", what, shown, 0.0, std::ceil(r.span_days * 10.0) / 10.0 + 0.1);
    std::cout << "wrote " << out_ << "/campaign.txt " << track << " " << out_ << "/track.png " << out_
              << "/track_all.png\n";
  }
  return 0;
}

}  // namespace calib::ground
