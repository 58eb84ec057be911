// Physical constants of the airframe (paper Table 1), actuator (Eq. 18),
// stepping and flight envelope (paper Table "Flight envelop"); SPEC defaults.
#pragma once

#include <limits>

namespace aeropilot::sim {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegToRad = kPi / 180.0;
inline constexpr double kRadToDeg = 180.0 / kPi;

struct AirframeParams {
  double mass_kg = 204.02;
  double iyy_kgm2 = 247.439;
  double s_ref_m2 = 0.0409;
  double d_ref_m = 0.2286;
  double g_mps2 = 9.8;  // the paper's g in the equations of motion
};

struct ActuatorParams {
  double omega_rad_s = 150.0;
  double zeta = 0.7;
};

inline constexpr double kControlDt = 0.01;   // s, action held over one step
inline constexpr int kDefaultSubsteps = 5;   // RK4 substeps per control step
inline constexpr int kEpisodeSteps = 200;    // truncation length (2 s)
inline constexpr double kDefaultCommand = 100.0;  // m/s^2 step command
// Reward per remaining step of a diverged episode (SPEC).
inline constexpr double kDefaultDivergedStepReward = -10.0;
inline constexpr double kInfinity = std::numeric_limits<double>::infinity();

// Envelope of the initial conditions (uniform draws).
inline constexpr double kAlpha0MaxDeg = 20.0;
inline constexpr double kMach0Min = 2.0, kMach0Max = 4.0;
inline constexpr double kH0Min = 6000.0, kH0Max = 14000.0;

// Fin-command bound of the learning-from-scratch action mode.
inline constexpr double kFinCommandMaxRad = 30.0 * kDegToRad;

}  // namespace aeropilot::sim
