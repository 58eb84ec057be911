#include "trainer/ddpg/learning_rate_schedule.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace aeropilot::ddpg {

double LearningRateSchedule::Fraction(int64_t update) const {
  if (kind == LearningRateScheduleKind::kConstant) return 1.0;
  const double p = horizon_updates > 0
                       ? std::min(1.0, static_cast<double>(update) / static_cast<double>(horizon_updates))
                       : 1.0;
  if (kind == LearningRateScheduleKind::kLinear) return 1.0 - (1.0 - final_fraction) * p;
  return final_fraction + (1.0 - final_fraction) * 0.5 * (1.0 + std::cos(std::numbers::pi * p));
}

}  // namespace aeropilot::ddpg
