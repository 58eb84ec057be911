// The closed-loop state an episode starts from (SPEC "Stepping"): level
// flight (q0 = 0, theta0 = alpha0), actuator at rest, integrator xI = 0.
// sim::Episode::Reset and the margin computation both start here.
#pragma once

#include "server/sim/plant_state.h"

namespace aeropilot::sim {

inline PlantState LevelFlightState(double alpha0_rad, double mach0, double h0_m) {
  PlantState x{};
  x[kAlpha] = alpha0_rad;
  x[kTheta] = alpha0_rad;  // gamma0 = theta0 - alpha0 = 0
  x[kMach] = mach0;
  x[kH] = h0_m;
  return x;
}

}  // namespace aeropilot::sim
