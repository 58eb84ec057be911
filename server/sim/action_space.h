// Observation and action spaces of the two action modes.
#pragma once

#include <span>

#include "absl/status/status.h"
#include "server/sim/episode_config.h"

namespace aeropilot::sim {

struct Dimension {
  const char* name;
  const char* unit;
  double low;
  double high;
};

// gains: (K_DC, K_A, K_I, K_g) within +-(3, 0.05, 100, 2); fin: delta_c in +-30 deg.
std::span<const Dimension> ActionSpace(ActionMode mode);
// gains: (alpha, M, h); fin: (alpha, q, M, h, a_z, a_ref). Unbounded (+-inf).
std::span<const Dimension> ObservationSpace(ActionMode mode);

inline constexpr int kMaxActionSize = 4;
inline constexpr int kMaxObservationSize = 6;

// OK if `action` has the mode's length and finite entries, else
// INVALID_ARGUMENT "action: <why>" or "action[<i>] (<name>): <why>", e.g.
// "action[2] (K_I): must be finite, got nan" (callers prefix their field).
absl::Status ValidateAction(ActionMode mode, std::span<const double> action);

}  // namespace aeropilot::sim
