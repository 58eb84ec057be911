#include "server/eval/gain_table.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include "server/sim/constants.h"

#ifndef AEROPILOT_BASELINE_TABLE
#define AEROPILOT_BASELINE_TABLE "server/eval/data/baseline_gains.csv"
#endif

namespace aeropilot::eval {
namespace {

absl::Status CheckAxis(const std::vector<double>& axis, const char* name) {
  if (axis.empty()) return absl::InvalidArgumentError(std::string(name) + ": must not be empty");
  for (size_t i = 0; i < axis.size(); ++i) {
    if (!std::isfinite(axis[i])) {
      return absl::InvalidArgumentError(std::string(name) + "[" + std::to_string(i) +
                                        "]: must be finite");
    }
    if (i > 0 && !(axis[i] > axis[i - 1])) {
      return absl::InvalidArgumentError(std::string(name) + ": must be strictly increasing");
    }
  }
  return absl::OkStatus();
}

// The whole of `cell` as a number (std::strtod; no exceptions).
bool ParseNumber(const std::string& cell, double* out) {
  if (cell.empty()) return false;
  char* end = nullptr;
  *out = std::strtod(cell.c_str(), &end);
  return end == cell.c_str() + cell.size();
}

// Index i and weight w with x ~ (1 - w) axis[i] + w axis[i + 1], clamped.
void Locate(const std::vector<double>& axis, double x, size_t& i, double& w) {
  if (axis.size() == 1 || x <= axis.front()) {
    i = 0;
    w = 0.0;
    return;
  }
  if (x >= axis.back()) {
    i = axis.size() - 2;
    w = 1.0;
    return;
  }
  i = static_cast<size_t>(std::upper_bound(axis.begin(), axis.end(), x) - axis.begin()) - 1;
  w = (x - axis[i]) / (axis[i + 1] - axis[i]);
}

}  // namespace

absl::StatusOr<GainTable> GainTable::Make(std::vector<double> a, std::vector<double> m,
                                           std::vector<double> h, std::vector<sim::Gains> g) {
  GainTable t;
  t.alpha_ = std::move(a);
  t.mach_ = std::move(m);
  t.h_ = std::move(h);
  t.gains_ = std::move(g);
  if (absl::Status s = t.Validate(); !s.ok()) return s;
  return t;
}

absl::Status GainTable::Validate() const {
  for (absl::Status s : {CheckAxis(alpha_, "abs_alpha_deg"), CheckAxis(mach_, "mach"),
                         CheckAxis(h_, "h_m")}) {
    if (!s.ok()) return s;
  }
  const size_t n = alpha_.size() * mach_.size() * h_.size();
  if (gains_.size() != n) {
    return absl::InvalidArgumentError("gains: has " + std::to_string(gains_.size()) +
                                      " entries, the grid needs " + std::to_string(n));
  }
  static const char* names[4] = {"k_dc", "k_a", "k_i", "k_g"};
  for (size_t i = 0; i < n; ++i) {
    const auto arr = gains_[i].ToArray();
    for (int j = 0; j < 4; ++j) {
      if (!std::isfinite(arr[j])) {
        return absl::InvalidArgumentError("gains[" + std::to_string(i) + "]." + names[j] +
                                          ": must be finite");
      }
    }
  }
  return absl::OkStatus();
}

sim::Gains GainTable::At(double alpha_rad, double mach, double h_m) const {
  size_t ia, im, ih;
  double wa, wm, wh;
  Locate(alpha_, std::abs(alpha_rad) * sim::kRadToDeg, ia, wa);
  Locate(mach_, mach, im, wm);
  Locate(h_, h_m, ih, wh);
  std::array<double, 4> acc = {0, 0, 0, 0};
  for (int da = 0; da < 2; ++da) {
    const double fa = da ? wa : 1.0 - wa;
    if (fa == 0.0) continue;
    for (int dm = 0; dm < 2; ++dm) {
      const double fm = dm ? wm : 1.0 - wm;
      if (fm == 0.0) continue;
      for (int dh = 0; dh < 2; ++dh) {
        const double fh = dh ? wh : 1.0 - wh;
        if (fh == 0.0) continue;
        const auto g = GainAt(ia + da, im + dm, ih + dh).ToArray();
        for (int j = 0; j < 4; ++j) acc[j] += fa * fm * fh * g[j];
      }
    }
  }
  return sim::Gains::FromArray(acc.data());
}

absl::StatusOr<std::vector<GainTableRow>> ReadGainTableCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(path + ": cannot open");
  std::vector<GainTableRow> rows;
  std::string line;
  int line_no = 0;
  bool header_seen = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    if (!header_seen) {
      header_seen = true;
      continue;
    }
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(ss, cell, ',')) {
      double x = 0;
      if (!ParseNumber(cell, &x)) {
        return absl::InvalidArgumentError(path + ":" + std::to_string(line_no) +
                                          ": bad number '" + cell + "'");
      }
      v.push_back(x);
    }
    if (v.size() != 11) {
      return absl::InvalidArgumentError(path + ":" + std::to_string(line_no) +
                                        ": expected 11 columns, got " + std::to_string(v.size()));
    }
    GainTableRow r;
    r.abs_alpha_deg = v[0];
    r.mach = v[1];
    r.h_m = v[2];
    r.gains = {v[3], v[4], v[5], v[6]};
    r.omega_n_rad_s = v[7];
    r.gm_db = v[8];
    r.pm_deg = v[9];
    r.meets_margins = v[10] != 0.0;
    rows.push_back(r);
  }
  if (rows.empty()) return absl::InvalidArgumentError(path + ": no rows");
  return rows;
}

absl::Status WriteGainTableCsv(const std::string& path, const std::vector<GainTableRow>& rows,
                               const std::vector<std::string>& comments) {
  std::ofstream out(path);
  if (!out) return absl::PermissionDeniedError(path + ": cannot write");
  for (const auto& c : comments) out << "# " << c << "\n";
  out << "abs_alpha_deg,mach,h_m,k_dc,k_a,k_i,k_g,omega_n_rad_s,gm_db,pm_deg,meets_margins\n";
  char buf[512];
  for (const auto& r : rows) {
    std::snprintf(buf, sizeof buf, "%.6g,%.6g,%.6g,%.9g,%.9g,%.9g,%.9g,%.6g,%.4f,%.4f,%d\n",
                  r.abs_alpha_deg, r.mach, r.h_m, r.gains.k_dc, r.gains.k_a, r.gains.k_i,
                  r.gains.k_g, r.omega_n_rad_s, r.gm_db, r.pm_deg, r.meets_margins ? 1 : 0);
    out << buf;
  }
  out.close();
  if (!out) return absl::DataLossError(path + ": write failed");
  return absl::OkStatus();
}

absl::StatusOr<GainTable> TableFromRows(const std::vector<GainTableRow>& rows) {
  std::set<double> a, m, h;
  for (const auto& r : rows) {
    a.insert(r.abs_alpha_deg);
    m.insert(r.mach);
    h.insert(r.h_m);
  }
  std::vector<double> av(a.begin(), a.end()), mv(m.begin(), m.end()), hv(h.begin(), h.end());
  if (rows.size() != av.size() * mv.size() * hv.size()) {
    return absl::InvalidArgumentError("gain table: rows do not form a full grid");
  }
  std::vector<sim::Gains> g(rows.size());
  for (const auto& r : rows) {
    const size_t ia = std::lower_bound(av.begin(), av.end(), r.abs_alpha_deg) - av.begin();
    const size_t im = std::lower_bound(mv.begin(), mv.end(), r.mach) - mv.begin();
    const size_t ih = std::lower_bound(hv.begin(), hv.end(), r.h_m) - hv.begin();
    g[(ia * mv.size() + im) * hv.size() + ih] = r.gains;
  }
  return GainTable::Make(av, mv, hv, g);
}

std::string DefaultBaselineTablePath() { return AEROPILOT_BASELINE_TABLE; }

}  // namespace aeropilot::eval
