// How the actor's and critics' Adam learning rates move over a run's
// gradient updates: constant (the paper's), or from the configured rate down
// to final_fraction of it, linearly or along a half cosine. The horizon is
// the run's planned update count (trainer/run_setup.cc derives it from the
// run's own episodes, episode length, warm-up and updates per step); past it
// the rate stays at its final value.
#pragma once

#include <cstdint>

namespace aeropilot::ddpg {

enum class LearningRateScheduleKind { kConstant, kLinear, kCosine };

struct LearningRateSchedule {
  LearningRateScheduleKind kind = LearningRateScheduleKind::kConstant;
  double final_fraction = 0.1;  // of the configured rate, at the horizon (not constant)
  int64_t horizon_updates = 0;  // updates over which it moves (<= 0: at its end at once)

  // The factor on the configured rate for the update that has `update`
  // updates before it, p = min(update / horizon, 1):
  //   constant 1;  linear 1 - (1 - f) p;  cosine f + (1 - f) (1 + cos(pi p)) / 2.
  double Fraction(int64_t update) const;
};

}  // namespace aeropilot::ddpg
