// Gain and phase margins by the paper's numerical method (Section VI-C):
// a gain k or a pure delay dt before the actuator, the smallest destabilising
// value found by bisection on the nonlinear closed loop; GM = 20 log10 k,
// PM = 360 f dt with f the oscillation frequency read from the response. A
// linearised cross-check at the post-step trim sits beside each result.
// Instability test, delay line and tolerances: docs/eval.md.
#pragma once

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "server/eval/gain_policy.h"
#include "server/eval/linear_model.h"
#include "server/sim/airframe.h"

namespace aeropilot::eval {

struct MarginOptions {
  double alpha0_rad = 0.0;
  double mach0 = 3.0;
  double command_mps2 = 100.0;
  double duration_s = 3.0;
  int substeps = 20;               // RK4 substeps per 0.01 s control step
  int decision_interval = 1;       // control steps each decision of the policy is held
  double gain_tolerance_db = 0.005;  // bisection stops when the bracket is this narrow
  double delay_tolerance_s = 1e-5;
  double max_gain = 1000.0;        // GM reported as +inf above 60 dB
  double max_delay_s = 1.0;
  double analysis_from_s = 0.5;    // the instability test reads the response from here on
  double divergence_limit_rad = 1.5707963267948966;  // |alpha| or |delta| beyond: diverged
  double min_gm_db = 6.0;          // pass/fail thresholds
  double min_pm_deg = 45.0;
};

// What is done to the loop at the actuator input: delta_c -> k delta_c(t - delay).
struct LoopPerturbation {
  double gain = 1.0;
  double delay_s = 0.0;
};

// A response sampled every control step, plus delta_dot at every substep
// averaged over the last decision interval (the instability test's signal:
// the average removes the ripple that gains held per step put on delta_dot
// and the forced step at every gain change of a policy deciding every N
// steps; from the end of the first interval on).
struct BrokenLoopResponse {
  std::vector<double> t, az, delta, alpha, mach;  // every 0.01 s
  std::vector<double> fine_t, fine_delta_dot;     // every substep (interval-averaged)
  bool diverged = false;  // non-finite state, |alpha| or |delta| beyond the limit
  double analysis_from_s = 0.5;
};

// One trial: from the sim's initial state (sim::LevelFlightState at alpha0,
// Mach0, h0_m), the three-loop closed loop with the perturbation at the
// actuator input, integrated by the sim's RK4 (sim::Rk4Step); the policy is
// asked every decision_interval control steps with the gains-mode
// observation (sim::ObserveGains).
BrokenLoopResponse SimulateBrokenLoop(const GainPolicy& policy, const sim::AirframeModel& model,
                                      double h0_m, const MarginOptions& options,
                                      const LoopPerturbation& perturbation);

// Half-cycle amplitudes of delta_dot below this [rad/s] are not an
// oscillation: the settling of a slow transient, gain tables' breakpoints and
// a state-dependent policy leave wiggles of 1e-3 rad/s at a few Hz, while
// the step excites a near-critical mode at 0.1-10 rad/s.
inline constexpr double kMarginOscillationFloor = 1e-2;
// A growing oscillation lasts to the end of the run (see OscillationOptions).
inline constexpr double kMarginQuietAtEndS = 0.3;
// A perturbed trial is unstable when its departure from the nominal response
// grows faster than this [1/s of ln amplitude]: the envelope by more than
// 5 % per second (docs/eval.md, how it was calibrated).
inline constexpr double kMarginMinGrowthPerS = 0.05;

// Unstable: diverged, or delta_dot carries a growing oscillation from
// analysis_from_s on: its own (nominal == nullptr: the unperturbed loop), or
// else its difference from the nominal response (AnalyseDeviation), so that
// a decaying oscillation or the nominal's own ripple is never unstable.
// `frequency_hz` receives the oscillation frequency when non-null, and
// `from_oscillation` whether that frequency came from the analysed half
// having oscillated (false: read from an early, short record instead).
bool IsUnstable(const BrokenLoopResponse& r, const BrokenLoopResponse* nominal = nullptr,
                double* frequency_hz = nullptr, bool* from_oscillation = nullptr);

struct LinearCrossCheck {
  TrimPoint trim;
  LinearMarginResult margins;
};

struct HeightMarginResult {
  double height_m = 0;
  bool nominal_stable = false;
  double critical_gain = 0;      // +inf if nothing up to max_gain destabilises
  double gm_db = 0;
  double critical_delay_s = 0;
  double oscillation_hz = 0;
  std::string oscillation_measured_on;  // which run f was read from
  bool pm_frequency_from_oscillation = false;  // that run oscillated in the analysed half
  double pm_deg = 0;
  bool gm_pass = false, pm_pass = false;
  // JudgePhaseMargin: whether the nonlinear PM can be trusted, why not, and
  // what pm_pass was decided on ("nonlinear", "linear (...)", "none (...)").
  bool pm_reliable = false;
  std::string pm_unreliable_reason, pm_verdict_basis;
  LinearCrossCheck linear;
  bool linear_ok = false;        // false if no post-step trim exists (linear_error says why)
  std::string linear_error;
  BrokenLoopResponse nominal, at_critical_gain, at_critical_delay;
};

// The nonlinear and linear critical delays may differ by at most this factor
// for the nonlinear PM to count.
inline constexpr double kMaxCriticalDelayRatio = 2.0;

// The PM verdict: the nonlinear PM 360 f dt is unreliable, and not counted,
// when f was not read from an oscillating run, when it exceeds 180 deg, or
// when the nonlinear and linear critical delays disagree by more than
// kMaxCriticalDelayRatio; pm_pass then follows the linear PM (if there is a
// trim), and pm_verdict_basis names the basis.
void JudgePhaseMargin(const MarginOptions& options, HeightMarginResult* result);

// Stops early (returns what it has) when `stop` becomes true; `on_trial` is
// called after every simulated trial.
HeightMarginResult ComputeMargins(const GainPolicy& policy, double h0_m,
                                  const MarginOptions& options,
                                  const std::atomic<bool>* stop = nullptr,
                                  const std::function<void()>& on_trial = {});

// The linear cross-check alone: loop broken at the actuator input,
// short-period model at the closed loop's steady pull-up at (mach0, h0).
// FAILED_PRECONDITION when there is no such trim (TrimClosedLoop).
absl::StatusOr<LinearCrossCheck> LinearMarginsAtPostStepTrim(const GainPolicy& policy,
                                                             const sim::AirframeModel& model,
                                                             double h0_m,
                                                             const MarginOptions& options);

}  // namespace aeropilot::eval
