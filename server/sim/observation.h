// What a policy sees of the closed-loop state (paper Eq. 22b; SPEC
// "Observation and action"), defined once: sim::Episode::Observe and the
// evaluators that fly a state without an Episode (margins) both read it here.
#pragma once

#include <array>
#include <span>

#include "server/sim/episode_config.h"
#include "server/sim/plant_state.h"

namespace aeropilot::sim {

// Gains mode: (alpha [rad], M [-], h [m]), in ObservationSpace(kGains) order.
inline constexpr int kGainsObservationSize = 3;
using GainsObservation = std::array<double, kGainsObservationSize>;
GainsObservation ObserveGains(const PlantState& x);

// The observation of `mode` into `out` (at least kMaxObservationSize
// entries): gains mode as ObserveGains; fin mode (alpha, q, M, h, a_z, a_ref)
// with `az` the normal acceleration of x and `az_ref` the reward's target.
// Returns the number of entries written.
int Observe(ActionMode mode, const PlantState& x, double az, double az_ref,
            std::span<double> out);

}  // namespace aeropilot::sim
