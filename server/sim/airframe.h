// Nonlinear longitudinal airframe (paper Eqs. 15, 17, 19) with its actuator
// (Eq. 18). Signs exactly as printed in the paper (SPEC).
#pragma once

#include "server/sim/aero.h"
#include "server/sim/constants.h"
#include "server/sim/plant_state.h"

namespace aeropilot::sim {

struct AirframeModel {
  AirframeParams params;
  ActuatorParams actuator;
  AeroCoefficients aero;
  // +1: C_A enters as printed (literal paper, the default); -1 flips it to
  // act as physical drag in the Mach equation.
  double ca_sign = 1.0;
};

struct AirframeRates {
  double alpha_dot, q_dot, theta_dot, mach_dot, h_dot;
  double az;  // normal acceleration V * gamma_dot = V (q - alpha_dot) [m/s^2]
};

// Rates of the five airframe states at (alpha, q, theta, M, h) with fin angle
// delta. Pure function of its inputs.
AirframeRates AirframeDerivatives(const AirframeModel& model, double alpha, double q,
                                  double theta, double mach, double h, double delta);

// a_z of a closed-loop state (depends on the airframe states and delta only).
double NormalAcceleration(const AirframeModel& model, const PlantState& x);

// delta_ddot of the second-order actuator driven by delta_c.
double ActuatorAcceleration(const ActuatorParams& p, double delta, double delta_dot,
                            double delta_c);

}  // namespace aeropilot::sim
