// Pole placement for the three-loop autopilot on the short-period model:
// the closed loop of (alpha, q, x_I) with delta = delta_c (actuator ignored,
// as in the classical design) gets the characteristic polynomial
//   (s + 1/tau) (s^2 + 2 zeta omega_n s + omega_n^2),
// and K_DC makes the DC gain a_z / a_zc one (with the actuator included).
#pragma once

#include <array>
#include <optional>
#include <vector>

#include "server/eval/linear_model.h"
#include "server/sim/autopilot.h"

namespace aeropilot::eval {

struct PoleTarget {
  double real_pole_tau_s = 0.3;  // real pole at -1/tau
  double zeta = 0.7;
  double omega_n = 20.0;         // rad/s
};

// Every gain set (K_DC, K_A, K_I, K_g) with K_A, K_I > 0 and K_g < 0 that
// places the poles (K_g is the root of a scalar equation, searched over
// [-k_g_max, 0)). Ordered by increasing |K_g|. Empty if none.
std::vector<sim::Gains> PlacePoles(const ShortPeriodModel& sp, const sim::ActuatorParams& act,
                                   const PoleTarget& target, double k_g_max = 5.0);

// Characteristic polynomial coefficients (c2, c1, c0) of s^3 + c2 s^2 + c1 s
// + c0 for the actuator-free closed loop with gains g (for tests and checks).
std::array<double, 3> ActuatorFreeCharacteristic(const ShortPeriodModel& sp,
                                                 const sim::Gains& g);

}  // namespace aeropilot::eval
