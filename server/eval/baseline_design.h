// The gain-scheduled classical baseline: at every grid point (|alpha|, Mach,
// h) trim the airframe, linearise the short period, place the poles (real
// pole at -1/0.3 s, zeta 0.7 pair at omega_n) and take the fastest omega_n
// whose loop, broken at the actuator input with the actuator included, keeps
// GM >= 6 dB and PM >= 47 deg (45 + 2 deg slack) with gains inside the action space. The
// result is the committed table server/eval/data/baseline_gains.csv (see
// docs/eval.md and tools/baseline/).
#pragma once

#include <string>
#include <vector>

#include "server/eval/gain_table.h"
#include "server/eval/pole_placement.h"
#include "server/sim/airframe.h"

namespace aeropilot::eval {

struct BaselineDesignSpec {
  double real_pole_tau_s = 0.3;
  double zeta = 0.7;
  double min_gm_db = 6.0;
  // 45 deg plus 2 deg of design slack: the gains are interpolated between
  // grid points and the margins are judged on the nonlinear loop.
  double min_pm_deg = 47.0;
  double omega_max_rad_s = 80.0;   // the scan starts here and walks down
  double omega_min_rad_s = 2.0;
  double omega_coarse_step = 1.0;  // then bisection to omega_tolerance
  double omega_tolerance = 0.01;
  std::vector<double> abs_alpha_deg = {0, 4, 8, 12, 16, 20, 25, 30, 40};
  std::vector<double> mach = {1.5, 2.0, 2.5, 3.0, 3.5, 4.0};
  std::vector<double> h_m = {6000, 8000, 10000, 12000, 14000};
};

// The design at one grid point. Where no omega_n meets both margins the
// point takes the stabilising design with the largest min(GM / 6 dB,
// PM / 45 deg) and meets_margins = false; where nothing stabilises within
// the action space, omega_n = 0 and the gains are filled in by
// DesignBaselineTable from the nearest designed |alpha| at the same Mach, h.
GainTableRow DesignAtPoint(const sim::AirframeModel& model, double abs_alpha_deg, double mach,
                           double h_m, const BaselineDesignSpec& spec);

// Every grid point in table order (alpha slowest, h fastest), over `threads`
// worker threads (the result does not depend on the count).
std::vector<GainTableRow> DesignBaselineTable(const BaselineDesignSpec& spec, int threads = 1);

// The comment lines written at the top of the CSV (method and grid).
std::vector<std::string> BaselineTableComments(const BaselineDesignSpec& spec);

}  // namespace aeropilot::eval
