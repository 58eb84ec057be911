// Step-response metrics of a_z against the step command a_zc, by their
// textbook definitions (docs/eval.md):
//  - rise time: from the first 10 % to the first 90 % crossing of the way
//    from a_z(0) to a_zc (linear interpolation between samples);
//  - overshoot: the largest excursion beyond a_zc, in the approach
//    direction, in % of |a_zc|;
//  - undershoot: the largest excursion from a_z(0) away from a_zc (the
//    non-minimum-phase dip), in % of |a_zc|;
//  - settling time: the first sample time after which |a_z - a_zc| stays
//    within 5 % of |a_zc|;
//  - steady-state error: |mean a_z over the last 10 % of samples - a_zc| in %
//    of |a_zc|;
//  - final error: |a_z at the last sample - a_zc| in % of |a_zc| (an episode
//    "tracks" when it did not diverge and this is below 20 %,
//    docs/baselines.md).
// Times that never occur are +inf.
#pragma once

#include <span>

namespace aeropilot::eval {

struct StepResponseMetrics {
  double rise_time_s = 0;
  double overshoot_pct = 0;
  double undershoot_pct = 0;
  double settling_time_s = 0;
  double steady_state_error_pct = 0;
  double final_error_pct = 0;
};

inline constexpr double kSettlingBand = 0.05;
inline constexpr double kSteadyStateFraction = 0.10;

// t and az of equal length >= 2; command nonzero.
StepResponseMetrics ComputeStepMetrics(std::span<const double> t, std::span<const double> az,
                                       double command);

}  // namespace aeropilot::eval
