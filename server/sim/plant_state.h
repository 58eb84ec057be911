// The closed-loop state integrated by RK4: airframe, actuator and the
// three-loop autopilot's integrator, in one array.
#pragma once

#include <array>

namespace aeropilot::sim {

enum StateIndex : int {
  kAlpha = 0,   // angle of attack [rad]
  kQ,           // pitch rate [rad/s]
  kTheta,       // pitch angle [rad]
  kMach,        // Mach number [-]
  kH,           // height [m]
  kDelta,       // fin angle (actuator position) [rad]
  kDeltaDot,    // fin rate [rad/s]
  kXi,          // autopilot integrator state
  kStateSize
};

using PlantState = std::array<double, kStateSize>;

}  // namespace aeropilot::sim
