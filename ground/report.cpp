#include "calib/ground/report.hpp"

#include <fstream>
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

}  // namespace calib::ground
