// Gains on a rectangular grid of |alpha|, Mach and h, interpolated
// trilinearly and held at the edge values outside the grid; with the CSV file
// format of the committed baseline table.
#pragma once

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/sim/autopilot.h"

namespace aeropilot::eval {

class GainTable {
 public:
  GainTable() = default;
  // Each axis non-empty and strictly increasing; gains.size() equals the
  // product of the axis sizes, row-major with h fastest:
  // gains[(i_alpha * n_mach + i_mach) * n_h + i_h]. Otherwise, or for
  // non-finite entries, INVALID_ARGUMENT naming the field ("abs_alpha_deg",
  // "gains[3].k_i: must be finite").
  static absl::StatusOr<GainTable> Make(std::vector<double> abs_alpha_deg, std::vector<double> mach,
                                        std::vector<double> h_m, std::vector<sim::Gains> gains);

  // Trilinear interpolation in (|alpha| [deg], Mach, h); alpha in radians.
  sim::Gains At(double alpha_rad, double mach, double h_m) const;

  const std::vector<double>& abs_alpha_deg() const { return alpha_; }
  const std::vector<double>& mach() const { return mach_; }
  const std::vector<double>& h_m() const { return h_; }
  const std::vector<sim::Gains>& gains() const { return gains_; }
  const sim::Gains& GainAt(size_t ia, size_t im, size_t ih) const {
    return gains_[(ia * mach_.size() + im) * h_.size() + ih];
  }

 private:
  absl::Status Validate() const;

  std::vector<double> alpha_, mach_, h_;
  std::vector<sim::Gains> gains_;
};

// One row of the baseline CSV: the grid point, its gains and what the
// design achieved there (linear margins with the actuator).
struct GainTableRow {
  double abs_alpha_deg = 0, mach = 0, h_m = 0;
  sim::Gains gains;
  double omega_n_rad_s = 0;
  double gm_db = 0, pm_deg = 0;
  bool meets_margins = false;
};

// CSV with '#' comment lines, a header row and one row per grid point in
// table order. NOT_FOUND if the file cannot be opened, INVALID_ARGUMENT
// naming the line on malformed input.
absl::StatusOr<std::vector<GainTableRow>> ReadGainTableCsv(const std::string& path);
absl::Status WriteGainTableCsv(const std::string& path, const std::vector<GainTableRow>& rows,
                               const std::vector<std::string>& comments);
// Builds the interpolation table from rows (grid inferred from the rows);
// INVALID_ARGUMENT if they do not form a full grid.
absl::StatusOr<GainTable> TableFromRows(const std::vector<GainTableRow>& rows);

// The committed baseline (server/eval/data/baseline_gains.csv); `path`
// overrides the location.
std::string DefaultBaselineTablePath();

}  // namespace aeropilot::eval
