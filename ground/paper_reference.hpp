#pragma once
// The paper's published rows (method.md section 8), printed next to ours.
#include <optional>
#include <string>

#include "calib/core/types.hpp"

namespace calib::ground {

struct PaperRow {
  Vec3 mean;
  Vec3 std;
};

// Our method name -> the paper's row it corresponds to: lsq_once is the
// paper's LSQ ((10) for known markers, (4),(5) for unknown ones), paper_observer
// its observer ((11), or (6),(7)). Other methods have no published counterpart.
std::optional<PaperRow> paper_row(int table, const std::string& method, int n_st);

}  // namespace calib::ground
