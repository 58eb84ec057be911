#include "server/eval/margins.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "server/eval/oscillation.h"
#include "server/sim/closed_loop.h"
#include "server/sim/constants.h"
#include "server/sim/initial_state.h"
#include "server/sim/observation.h"

namespace aeropilot::eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool Stopped(const std::atomic<bool>* stop) { return stop && stop->load(std::memory_order_relaxed); }

// The delay line: the autopilot's fin command at every substep boundary;
// read back at t - delay by linear interpolation (zero before t = 0, when
// the autopilot output was zero; extrapolated from the last two samples if
// the delay is shorter than a substep).
class DelayLine {
 public:
  DelayLine(double h, size_t capacity) : h_(h) { v_.reserve(capacity); }
  void Push(double v) { v_.push_back(v); }
  double At(double t) const {
    if (t <= 0.0 || v_.empty()) return v_.empty() ? 0.0 : (t < 0.0 ? 0.0 : v_[0]);
    const double pos = t / h_;
    size_t i = static_cast<size_t>(pos);
    if (i + 1 >= v_.size()) i = v_.size() >= 2 ? v_.size() - 2 : 0;
    if (v_.size() < 2) return v_.back();
    const double f = pos - static_cast<double>(i);
    return v_[i] + f * (v_[i + 1] - v_[i]);
  }

 private:
  double h_;
  std::vector<double> v_;
};

bool Finite(const sim::PlantState& x) {
  for (double v : x) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

sim::Gains GainsAtState(const GainPolicy& policy, const sim::PlantState& x) {
  return policy.GainsFor(sim::ObserveGains(x));
}

}  // namespace

void JudgePhaseMargin(const MarginOptions& o, HeightMarginResult* res) {
  std::string why;
  auto add = [&](const std::string& reason) { why += (why.empty() ? "" : "; ") + reason; };
  if (!res->pm_frequency_from_oscillation) {
    add("its frequency was not read from an oscillating run");
  }
  if (!(res->pm_deg <= 180.0)) add("it exceeds 180 deg");
  const double linear_delay = res->linear.margins.critical_delay_s;
  if (res->linear_ok && std::isfinite(linear_delay) && linear_delay > 0.0 &&
      std::isfinite(res->critical_delay_s) && res->critical_delay_s > 0.0) {
    const double ratio = std::max(res->critical_delay_s / linear_delay,
                                  linear_delay / res->critical_delay_s);
    if (ratio > kMaxCriticalDelayRatio) {
      char buf[160];
      std::snprintf(buf, sizeof buf,
                    "the nonlinear and linear critical delays differ by a factor %.3g (> %g)",
                    ratio, kMaxCriticalDelayRatio);
      add(buf);
    }
  }
  res->pm_reliable = why.empty();
  res->pm_unreliable_reason = why;
  if (res->pm_reliable) {
    res->pm_pass = res->pm_deg > o.min_pm_deg;
    res->pm_verdict_basis = "nonlinear";
  } else if (res->linear_ok) {
    res->pm_pass = res->linear.margins.pm_deg > o.min_pm_deg;
    res->pm_verdict_basis = "linear (nonlinear PM unreliable: " + why + ")";
  } else {
    res->pm_pass = false;
    res->pm_verdict_basis = "none (nonlinear PM unreliable: " + why + "; no linear cross-check)";
  }
}

BrokenLoopResponse SimulateBrokenLoop(const GainPolicy& policy, const sim::AirframeModel& model,
                                      double h0_m, const MarginOptions& o,
                                      const LoopPerturbation& p) {
  BrokenLoopResponse r;
  sim::PlantState x = sim::LevelFlightState(o.alpha0_rad, o.mach0, h0_m);
  const int steps = static_cast<int>(std::lround(o.duration_s / sim::kControlDt));
  const double h = sim::kControlDt / o.substeps;
  r.t.reserve(steps + 1);
  r.fine_t.reserve(static_cast<size_t>(steps) * o.substeps + 1);
  auto sample = [&](double t) {
    r.t.push_back(t);
    r.az.push_back(sim::NormalAcceleration(model, x));
    r.delta.push_back(x[sim::kDelta]);
    r.alpha.push_back(x[sim::kAlpha]);
    r.mach.push_back(x[sim::kMach]);
  };
  sample(0.0);
  r.analysis_from_s = o.analysis_from_s;
  // Running mean of delta_dot over the last decision interval (a ring of
  // substeps): it removes the ripple that gains held per step put on
  // delta_dot and, for a policy deciding every N steps, the forced step the
  // actuator rate takes at every gain change (a train at the decision rate,
  // which the mean over one period cancels; docs/eval.md).
  const int interval = std::max(1, o.decision_interval);
  std::vector<double> ring(static_cast<size_t>(o.substeps) * interval, 0.0);
  double ring_sum = 0.0;
  size_t ring_pos = 0;

  sim::ControlInput u;
  u.mode = sim::ControlInput::Mode::kThreeLoop;
  u.az_cmd = o.command_mps2;
  const bool delayed = p.delay_s > 0.0;
  DelayLine line(h, static_cast<size_t>(steps) * o.substeps + 2);
  double t = 0.0;
  // The actuator sees k delta_c(t - delay): the autopilot itself
  // (integrator included) runs undelayed inside the same RK4, its fin
  // command cut from the actuator (loop_gain 0) and fed back delayed.
  const sim::FinOffsetAt delayed_fin = [&](double ts) { return p.gain * line.At(ts - p.delay_s); };
  for (int k = 0; k < steps; ++k) {
    if (k % interval == 0) u.gains = GainsAtState(policy, x);
    for (int s = 0; s < o.substeps; ++s) {
      if (!delayed) {
        u.loop_gain = p.gain;
        u.fin_offset = 0.0;
        sim::Rk4Step(model, u, h, x);
      } else {
        line.Push(sim::CommandedFin(model, x, u));
        sim::ControlInput cut = u;
        cut.loop_gain = 0.0;
        sim::Rk4Step(model, cut, t, h, delayed_fin, x);
      }
      t = (static_cast<double>(k) * o.substeps + s + 1) * h;
      if (!Finite(x) || !(std::abs(x[sim::kAlpha]) < o.divergence_limit_rad) ||
          !(std::abs(x[sim::kDelta]) < o.divergence_limit_rad)) {
        r.diverged = true;
        return r;
      }
      ring_sum += x[sim::kDeltaDot] - ring[ring_pos];
      ring[ring_pos] = x[sim::kDeltaDot];
      ring_pos = (ring_pos + 1) % ring.size();
      if (k >= interval) {  // once the ring holds a full decision interval
        r.fine_t.push_back(t - 0.5 * interval * sim::kControlDt);
        r.fine_delta_dot.push_back(ring_sum / static_cast<double>(ring.size()));
      }
    }
    sample((k + 1) * sim::kControlDt);
  }
  return r;
}

bool IsUnstable(const BrokenLoopResponse& r, const BrokenLoopResponse* nominal,
                double* frequency_hz, bool* from_oscillation) {
  OscillationOptions o;
  o.from_t = r.analysis_from_s;
  o.amplitude_floor = kMarginOscillationFloor;
  o.min_half_cycles = 6;
  o.max_quiet_at_end_s = kMarginQuietAtEndS;
  const OscillationAnalysis a =
      nominal ? AnalyseDeviation(r.fine_t, r.fine_delta_dot, nominal->fine_t,
                                 nominal->fine_delta_dot, o, kMarginMinGrowthPerS)
              : AnalyseOscillation(r.fine_t, r.fine_delta_dot, o);
  if (from_oscillation) *from_oscillation = a.frequency_hz > 0.0;
  if (frequency_hz) {
    *frequency_hz = a.frequency_hz;
    if (*frequency_hz == 0.0 && r.fine_t.size() > 1) {
      // A run that diverged early has few half-cycles after analysis_from_s:
      // read f from whatever oscillation it had after the first 0.2 s.
      OscillationOptions early = o;
      early.from_t = std::min(0.2, r.analysis_from_s);
      early.min_half_cycles = 3;
      early.max_quiet_at_end_s = 1e300;
      *frequency_hz = AnalyseOscillation(r.fine_t, r.fine_delta_dot, early).frequency_hz;
    }
  }
  return r.diverged || a.growing;
}

absl::StatusOr<LinearCrossCheck> LinearMarginsAtPostStepTrim(const GainPolicy& policy,
                                                             const sim::AirframeModel& model,
                                                             double h0_m,
                                                             const MarginOptions& o) {
  // The trim freezes Mach and h; the gains are those observed there.
  auto gains_at = [&](double alpha) {
    sim::PlantState x{};
    x[sim::kAlpha] = alpha;
    x[sim::kMach] = o.mach0;
    x[sim::kH] = h0_m;
    return GainsAtState(policy, x);
  };
  absl::StatusOr<TrimPoint> trim = TrimClosedLoop(model, gains_at, o.command_mps2, o.mach0, h0_m);
  if (!trim.ok()) return trim.status();
  LinearCrossCheck c;
  c.trim = *trim;
  const sim::Gains g = gains_at(c.trim.alpha);
  c.margins = ComputeLinearMargins(MakeBrokenLoop(Linearise(model, c.trim), model.actuator, g));
  return c;
}

HeightMarginResult ComputeMargins(const GainPolicy& policy, double h0_m, const MarginOptions& o,
                                  const std::atomic<bool>* stop,
                                  const std::function<void()>& on_trial) {
  const sim::AirframeModel model;
  HeightMarginResult res;
  res.height_m = h0_m;
  // The unperturbed loop is judged on its own response; every perturbed
  // trial on its departure from that one.
  res.nominal = SimulateBrokenLoop(policy, model, h0_m, o, {1.0, 0.0});
  res.nominal_stable = !IsUnstable(res.nominal);
  if (on_trial) on_trial();
  auto trial = [&](const LoopPerturbation& p, double* f = nullptr, bool* oscillated = nullptr) {
    BrokenLoopResponse r = SimulateBrokenLoop(policy, model, h0_m, o, p);
    const bool unstable = IsUnstable(r, &res.nominal, f, oscillated);
    if (on_trial) on_trial();
    return std::make_pair(unstable, std::move(r));
  };

  absl::StatusOr<LinearCrossCheck> linear =
      LinearMarginsAtPostStepTrim(policy, model, h0_m, o);
  res.linear_ok = linear.ok();
  if (linear.ok()) {
    res.linear = *linear;
  } else {
    res.linear_error = std::string(linear.status().message());
  }
  if (!res.nominal_stable) {
    // Unstable as it stands: no margin at all.
    res.critical_gain = 1.0;
    res.gm_db = 0.0;
    res.pm_reliable = true;  // a fail that needs no frequency
    res.pm_verdict_basis = "nonlinear: unstable without perturbation";
    return res;
  }

  // Gain margin: double k until unstable, then bisect in log k.
  double lo = 1.0, hi = 2.0;
  BrokenLoopResponse at_hi;
  bool found = false;
  while (hi <= o.max_gain && !Stopped(stop)) {
    auto r = trial({hi, 0.0});
    if (r.first) {
      at_hi = std::move(r.second);
      found = true;
      break;
    }
    lo = hi;
    hi *= 2.0;
  }
  if (found) {
    while (20.0 * std::log10(hi / lo) > o.gain_tolerance_db && !Stopped(stop)) {
      const double mid = std::sqrt(lo * hi);
      auto r = trial({mid, 0.0});
      if (r.first) {
        hi = mid;
        at_hi = std::move(r.second);
      } else {
        lo = mid;
      }
    }
    res.critical_gain = std::sqrt(lo * hi);
    res.gm_db = 20.0 * std::log10(res.critical_gain);
    res.at_critical_gain = std::move(at_hi);
  } else {
    res.critical_gain = kInf;
    res.gm_db = kInf;
  }
  res.gm_pass = res.gm_db > o.min_gm_db;

  // Phase margin: grow the delay until unstable, bisect. f is read from the
  // just-unstable response; if that one diverged before it had settled
  // into its oscillation, from the just-stable one (at the critical delay
  // both oscillate at the crossover frequency).
  double dlo = 0.0, dhi = 0.005;
  found = false;
  double f_hi = 0.0, f_lo = 0.0;
  bool osc_hi = false, osc_lo = false;
  bool hi_diverged = false;
  BrokenLoopResponse at_dhi;
  while (dhi <= o.max_delay_s && !Stopped(stop)) {
    double f = 0;
    bool oscillated = false;
    auto r = trial({1.0, dhi}, &f, &oscillated);
    if (r.first) {
      hi_diverged = r.second.diverged;
      at_dhi = std::move(r.second);
      f_hi = f;
      osc_hi = oscillated;
      found = true;
      break;
    }
    dlo = dhi;
    f_lo = f;
    osc_lo = oscillated;
    dhi *= 2.0;
  }
  if (found) {
    while (dhi - dlo > o.delay_tolerance_s && !Stopped(stop)) {
      const double mid = 0.5 * (dlo + dhi);
      double f = 0;
      bool oscillated = false;
      auto r = trial({1.0, mid}, &f, &oscillated);
      if (r.first) {
        dhi = mid;
        f_hi = f;
        osc_hi = oscillated;
        hi_diverged = r.second.diverged;
        at_dhi = std::move(r.second);
      } else {
        dlo = mid;
        f_lo = f;
        osc_lo = oscillated;
      }
    }
    res.critical_delay_s = 0.5 * (dlo + dhi);
    const bool from_hi = !hi_diverged || f_lo <= 0.0;
    res.oscillation_hz = from_hi ? f_hi : f_lo;
    res.oscillation_measured_on = from_hi ? "just-unstable delay run" : "just-stable delay run";
    res.pm_frequency_from_oscillation = (from_hi ? osc_hi : osc_lo) && res.oscillation_hz > 0.0;
    res.pm_deg = 360.0 * res.oscillation_hz * res.critical_delay_s;
    res.at_critical_delay = std::move(at_dhi);
  } else {
    res.critical_delay_s = kInf;
    res.pm_deg = kInf;
  }
  JudgePhaseMargin(o, &res);
  return res;
}

}  // namespace aeropilot::eval
