#include "calib/ground/report.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <ostream>
#include <stdexcept>

#include "calib/ground/paper_reference.hpp"

namespace calib::ground {

void print_table(std::ostream& os, int table, const std::string& title, const std::vector<TableRow>& rows) {
  const std::string u = rows.empty() ? "" : rows.front().units;
  const bool metres = u == "m";
  os << title << "\n";
  os << std::left << std::setw(22) << "method" << std::right << std::setw(5) << "N_ST";
  static constexpr const char* kAngleCols[] = {"M1", "M2", "M3", "s1", "s2", "s3"};
  static constexpr const char* kMetreCols[] = {"Mx", "My", "Mz", "sx", "sy", "sz"};
  for (const char* c : metres ? kMetreCols : kAngleCols) os << std::setw(8) << c;
  os << "   | paper: " << (metres ? "Mx My Mz sx sy sz" : "M1 M2 M3 s1 s2 s3") << "\n";
  os << std::fixed << std::setprecision(1);
  for (const auto& r : rows) {
    os << std::left << std::setw(22) << r.method << std::right << std::setw(5) << r.n_st;
    for (int i = 0; i < 3; ++i) os << std::setw(8) << r.mean(i);
    for (int i = 0; i < 3; ++i) os << std::setw(8) << r.std(i);
    if (const auto p = paper_row(table, r.method, r.n_st)) {
      os << "   | ";
      for (int i = 0; i < 3; ++i) os << p->mean(i) << " ";
      for (int i = 0; i < 3; ++i) os << p->std(i) << (i < 2 ? " " : "");
    }
    os << "\n";
  }
  os << std::defaultfloat;
}

void write_json(const std::string& path, int table, const std::string& scenario, int runs, std::uint64_t seed,
                const std::vector<TableRow>& rows, const Provenance& provenance) {
  nlohmann::json j;
  j["provenance"] = to_json(provenance);
  j["table"] = table;
  j["scenario"] = scenario;
  j["runs"] = runs;
  j["seed"] = seed;
  j["rows"] = nlohmann::json::array();
  for (const auto& r : rows) {
    j["rows"].push_back({{"method", r.method},
                         {"n_st", r.n_st},
                         {"mean", {r.mean(0), r.mean(1), r.mean(2)}},
                         {"std", {r.std(0), r.std(1), r.std(2)}},
                         {"units", r.units},
                         {"n", r.n}});
  }
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path);
  f << j.dump(2) << "\n";
}

namespace {

void put(std::ostream& os, double v) {
  char b[32];
  std::snprintf(b, sizeof b, ",%.17g", v);
  os << b;
}
void put(std::ostream& os, const std::optional<Vec3>& v) {
  for (int i = 0; i < 3; ++i) {
    if (v) {
      put(os, (*v)(i));
    } else {
      os << ',';
    }
  }
}
template <class T>
void put(std::ostream& os, const std::optional<T>& v) {
  os << ',';
  if (v) os << static_cast<long long>(*v);
}

}  // namespace

void write_variants_csv(const std::string& path, const ExperimentResult& r, const std::string& comments) {
  bool referencing = false, bound = false;
  for (const VariantOutcome& v : r.variants) {
    bound = bound || v.bound_sigma_arcsec.has_value();
    for (const MethodOutcome& m : v.methods) referencing = referencing || m.referencing_error_m.has_value();
  }
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path);
  f << comments << "n_st,variant,theta1_true_arcsec,theta2_true_arcsec,theta3_true_arcsec";
  for (const std::string& m : r.methods) {
    for (int i = 1; i <= 3; ++i) f << ',' << m << "_err" << i << "_arcsec";
    for (int i = 1; i <= 3; ++i) f << ',' << m << "_sigma" << i << "_arcsec";
    f << ',' << m << "_converged," << m << "_iterations," << m << "_rejected";
    if (referencing) f << ',' << m << "_ref_err_x_m," << m << "_ref_err_y_m," << m << "_ref_err_z_m";
  }
  if (bound) f << ",bound_sigma1_arcsec,bound_sigma2_arcsec,bound_sigma3_arcsec";
  f << "\n";
  for (const VariantOutcome& v : r.variants) {
    if (v.methods.size() != r.methods.size()) throw std::logic_error("variant outcome without every method");
    f << v.n_st << ',' << v.variant;
    put(f, std::optional<Vec3>(v.theta_true_arcsec));
    for (const MethodOutcome& m : v.methods) {
      put(f, std::optional<Vec3>(m.error_arcsec));
      put(f, m.sigma_arcsec);
      put(f, m.converged);
      put(f, m.iterations);
      put(f, m.rejected);
      if (referencing) put(f, m.referencing_error_m);
    }
    if (bound) put(f, v.bound_sigma_arcsec);
    f << "\n";
  }
  if (!f) throw std::runtime_error("cannot write " + path);
}

std::vector<std::string> write_outputs(const OutputOptions& out, int table, const ExperimentResult& r,
                                       const std::vector<TableRow>& rows, const ExperimentOptions& opt,
                                       const sim::ScenarioSource& scenario) {
  std::vector<std::string> written;
  if (!out.json.empty()) {
    write_json(out.json, table, r.scenario, opt.runs, opt.seed, rows, provenance(scenario));
    written.push_back(out.json);
  }
  if (out.dir.empty()) return written;
  const std::filesystem::path dir(out.dir);
  std::filesystem::create_directories(dir);
  write_json((dir / kSummaryJson).string(), table, r.scenario, opt.runs, opt.seed, rows, provenance(scenario));
  written.push_back((dir / kSummaryJson).string());
  const CsvNotes notes{{"scenario", r.scenario}, {"seed", std::to_string(opt.seed)}, {"runs", std::to_string(opt.runs)}};
  write_variants_csv((dir / kVariantsCsv).string(), r, csv_comments(provenance(scenario), notes));
  written.push_back((dir / kVariantsCsv).string());
  return written;
}

}  // namespace calib::ground
