// The closed loop integrated inside one ODE: airframe + actuator + (three-loop
// autopilot or a direct fin command), advanced by classical RK4.
#pragma once

#include <functional>

#include "server/sim/airframe.h"
#include "server/sim/autopilot.h"
#include "server/sim/plant_state.h"

namespace aeropilot::sim {

// What drives the actuator during one control step (held constant over it).
struct ControlInput {
  enum class Mode { kThreeLoop, kDirectFin };
  Mode mode = Mode::kThreeLoop;
  Gains gains;              // kThreeLoop
  double az_cmd = 0.0;      // kThreeLoop: raw step command a_zc [m/s^2]
  double fin_command = 0;   // kDirectFin: delta_c [rad]
  // Loop-breaking hooks for margin tests: delta_c applied to the actuator is
  // loop_gain * delta_c + fin_offset (1 and 0 in normal flight).
  double loop_gain = 1.0;
  double fin_offset = 0.0;
};

// The fin command the control law produces at state x (before loop_gain).
double CommandedFin(const AirframeModel& model, const PlantState& x, const ControlInput& u);

// dx/dt of the whole closed loop.
PlantState ClosedLoopDerivative(const AirframeModel& model, const PlantState& x,
                                const ControlInput& u);

// One classical RK4 step of size h.
void Rk4Step(const AirframeModel& model, const ControlInput& u, double h, PlantState& x);

// Advances x by dt in `substeps` equal RK4 steps (substeps >= 1).
void AdvanceClosedLoop(const AirframeModel& model, const ControlInput& u, double dt,
                       int substeps, PlantState& x);

// A fin offset that varies within a step, as a function of absolute time:
// what a loop-breaking test feeds back (e.g. the delayed fin command of a
// phase-margin trial, with u.loop_gain = 0).
using FinOffsetAt = std::function<double(double t)>;

// One classical RK4 step of size h from time t, the same scheme as Rk4Step,
// with u.fin_offset replaced at each stage by fin_offset_at(stage time)
// (t, t + h/2, t + h/2, t + h). With a constant fin_offset_at it equals
// Rk4Step bit for bit.
void Rk4Step(const AirframeModel& model, const ControlInput& u, double t, double h,
             const FinOffsetAt& fin_offset_at, PlantState& x);

}  // namespace aeropilot::sim
