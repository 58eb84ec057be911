#include "trainer/gain_table.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

namespace aeropilot::trainer {

namespace {

absl::Status Error(const std::string& what) {
  return absl::InvalidArgumentError("network.pretrain_table: " + what);
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream s(line);
  std::string cell;
  while (std::getline(s, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

}  // namespace

absl::StatusOr<GainTable> ReadGainTable(const std::string& path,
                                        const std::vector<std::string>& observation_names,
                                        const nn::ObservationNormaliser& normaliser,
                                        const nn::ActionMap& map) {
  if (observation_names != std::vector<std::string>{"alpha", "mach", "h"})
    return Error("needs the gains mode's observation (alpha, mach, h)");
  std::ifstream in(path);
  if (!in) return Error("cannot read '" + path + "'");
  std::vector<std::string> header = {"alpha0_deg", "mach0", "h0_m"};
  for (const auto& d : map.dims()) header.push_back(d.name);
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (SplitCsv(line) != header) {
    std::string want;
    for (const auto& h : header) want += (want.empty() ? "" : ",") + h;
    return Error(path + ":1: header '" + line + "', expected '" + want + "'");
  }
  std::vector<std::vector<double>> rows;
  for (int number = 2; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::vector<std::string> cells = SplitCsv(line);
    std::vector<double> row;
    for (const auto& cell : cells) {
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      if (cell.empty() || *end != '\0' || !std::isfinite(v)) break;
      row.push_back(v);
    }
    if (row.size() != header.size() || cells.size() != header.size())
      return Error(path + ":" + std::to_string(number) + ": need " + std::to_string(header.size()) +
                   " finite numbers");
    rows.push_back(std::move(row));
  }
  if (rows.empty()) return Error(path + ": no rows");
  const int n = static_cast<int>(rows.size()), a = map.size();
  GainTable t{nn::MatrixF(3, n), nn::MatrixF(a, n)};
  constexpr double kDeg = std::numbers::pi / 180.0;
  for (int j = 0; j < n; ++j) {
    const double x[3] = {rows[j][0] * kDeg, rows[j][1], rows[j][2]};
    for (int i = 0; i < 3; ++i) t.obs(i, j) = static_cast<float>(normaliser.Apply(i, x[i]));
    for (int i = 0; i < a; ++i)
      t.u(i, j) = static_cast<float>(std::clamp(map.Unmap(i, rows[j][3 + i]), -0.999, 0.999));
  }
  return t;
}

}  // namespace aeropilot::trainer
