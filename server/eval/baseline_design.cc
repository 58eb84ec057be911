#include "server/eval/baseline_design.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "server/eval/linear_model.h"
#include "server/sim/action_space.h"
#include "server/sim/constants.h"

namespace aeropilot::eval {
namespace {

struct Candidate {
  bool stable = false;  // a pole placement exists, in bounds, closed loop stable
  sim::Gains gains;
  LinearMarginResult margins;
};

bool InActionSpace(const sim::Gains& g) {
  const auto space = sim::ActionSpace(sim::ActionMode::kGains);
  const auto a = g.ToArray();
  for (int i = 0; i < 4; ++i) {
    if (!(a[i] >= space[i].low && a[i] <= space[i].high)) return false;
  }
  return true;
}

// The pole placement at omega_n with the smallest |K_g| that is in bounds.
Candidate DesignAt(const sim::AirframeModel& model, const ShortPeriodModel& sp,
                   const BaselineDesignSpec& spec, double omega_n) {
  Candidate c;
  for (const sim::Gains& g : PlacePoles(sp, model.actuator, {spec.real_pole_tau_s, spec.zeta,
                                                             omega_n})) {
    if (!InActionSpace(g)) continue;
    c.stable = true;
    c.gains = g;
    c.margins = ComputeLinearMargins(MakeBrokenLoop(sp, model.actuator, g));
    break;
  }
  return c;
}

bool Meets(const Candidate& c, const BaselineDesignSpec& spec) {
  return c.stable && c.margins.closed_loop_stable && c.margins.gm_db >= spec.min_gm_db &&
         c.margins.pm_deg >= spec.min_pm_deg;
}

double Score(const Candidate& c, const BaselineDesignSpec& spec) {
  if (!c.stable || !c.margins.closed_loop_stable) return -1.0;
  return std::min(c.margins.gm_db / spec.min_gm_db, c.margins.pm_deg / spec.min_pm_deg);
}

GainTableRow RowFrom(double a, double m, double h, double w, const Candidate& c, bool meets) {
  GainTableRow r;
  r.abs_alpha_deg = a;
  r.mach = m;
  r.h_m = h;
  r.gains = c.gains;
  r.omega_n_rad_s = w;
  r.gm_db = std::isfinite(c.margins.gm_db) ? c.margins.gm_db : 99.0;
  r.pm_deg = c.margins.pm_deg;
  r.meets_margins = meets;
  return r;
}

}  // namespace

GainTableRow DesignAtPoint(const sim::AirframeModel& model, double abs_alpha_deg, double mach,
                           double h_m, const BaselineDesignSpec& spec) {
  const TrimPoint trim = TrimAtAlpha(model, abs_alpha_deg * sim::kDegToRad, mach, h_m);
  const ShortPeriodModel sp = Linearise(model, trim);
  // Walk omega_n down from the top until the margins hold, then bisect the
  // boundary between the last failing and the first passing value.
  double best_score = -1.0, best_w = 0.0;
  Candidate best;
  for (double w = spec.omega_max_rad_s; w >= spec.omega_min_rad_s - 1e-9;
       w -= spec.omega_coarse_step) {
    const Candidate c = DesignAt(model, sp, spec, w);
    if (Meets(c, spec)) {
      double pass = w, fail = w + spec.omega_coarse_step;
      Candidate at_pass = c;
      if (w < spec.omega_max_rad_s) {
        while (fail - pass > spec.omega_tolerance) {
          const double mid = 0.5 * (pass + fail);
          const Candidate cm = DesignAt(model, sp, spec, mid);
          if (Meets(cm, spec)) {
            pass = mid;
            at_pass = cm;
          } else {
            fail = mid;
          }
        }
      }
      return RowFrom(abs_alpha_deg, mach, h_m, pass, at_pass, true);
    }
    const double s = Score(c, spec);
    if (s > best_score) {
      best_score = s;
      best_w = w;
      best = c;
    }
  }
  if (best_score > 0) return RowFrom(abs_alpha_deg, mach, h_m, best_w, best, false);
  return RowFrom(abs_alpha_deg, mach, h_m, 0.0, Candidate{}, false);
}

std::vector<GainTableRow> DesignBaselineTable(const BaselineDesignSpec& spec, int threads) {
  const sim::AirframeModel model;
  const size_t na = spec.abs_alpha_deg.size(), nm = spec.mach.size(), nh = spec.h_m.size();
  std::vector<GainTableRow> rows(na * nm * nh);
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (size_t i = next++; i < rows.size(); i = next++) {
      const size_t ia = i / (nm * nh), im = (i / nh) % nm, ih = i % nh;
      rows[i] = DesignAtPoint(model, spec.abs_alpha_deg[ia], spec.mach[im], spec.h_m[ih], spec);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, threads); ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  // Points where nothing stabilises take the gains of the nearest designed
  // |alpha| below (or above) at the same Mach and h.
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].omega_n_rad_s > 0) continue;
    const size_t ia = i / (nm * nh), rest = i % (nm * nh);
    for (size_t d = 1; d < na; ++d) {
      bool found = false;
      for (long cand : {static_cast<long>(ia) - static_cast<long>(d), static_cast<long>(ia + d)}) {
        if (cand < 0 || cand >= static_cast<long>(na)) continue;
        const GainTableRow& src = rows[cand * nm * nh + rest];
        if (src.omega_n_rad_s > 0) {
          rows[i].gains = src.gains;
          found = true;
          break;
        }
      }
      if (found) break;
    }
  }
  return rows;
}

std::vector<std::string> BaselineTableComments(const BaselineDesignSpec& s) {
  auto list = [](const std::vector<double>& v) {
    std::string out;
    for (double x : v) out += (out.empty() ? "" : " ") + std::to_string(x).substr(0, 8);
    return out;
  };
  char head[256];
  std::snprintf(head, sizeof head,
                "pole placement: real pole -1/%.3g s, zeta %.3g pair at the fastest omega_n with "
                "GM >= %.3g dB and PM >= %.3g deg (actuator included), K_DC for unit DC gain",
                s.real_pole_tau_s, s.zeta, s.min_gm_db, s.min_pm_deg);
  return {"Gain-scheduled three-loop baseline, generated by aeropilot-baseline-table "
          "(tools/baseline); do not edit by hand.",
          head,
          "meets_margins = 0: no omega_n meets both margins (best compromise); omega_n = 0: "
          "nothing stabilises, gains copied from the nearest |alpha|.",
          "|alpha| [deg]: " + list(s.abs_alpha_deg),
          "Mach: " + list(s.mach),
          "h [m]: " + list(s.h_m)};
}

}  // namespace aeropilot::eval
