#include "server/sim/closed_loop.h"

namespace aeropilot::sim {
namespace {

// Derivative with the airframe rates already evaluated (a_z is needed by
// both the integrator and the caller).
PlantState Derivative(const AirframeModel& model, const PlantState& x, const ControlInput& u,
                      const AirframeRates& r) {
  double delta_c;
  double xi_dot = 0.0;
  if (u.mode == ControlInput::Mode::kThreeLoop) {
    xi_dot = IntegratorRate(u.gains, u.az_cmd, r.az, x[kQ]);
    delta_c = FinCommand(u.gains, x[kXi], x[kQ]);
  } else {
    delta_c = u.fin_command;
  }
  delta_c = u.loop_gain * delta_c + u.fin_offset;
  PlantState d;
  d[kAlpha] = r.alpha_dot;
  d[kQ] = r.q_dot;
  d[kTheta] = r.theta_dot;
  d[kMach] = r.mach_dot;
  d[kH] = r.h_dot;
  d[kDelta] = x[kDeltaDot];
  d[kDeltaDot] = ActuatorAcceleration(model.actuator, x[kDelta], x[kDeltaDot], delta_c);
  d[kXi] = xi_dot;
  return d;
}

AirframeRates Rates(const AirframeModel& model, const PlantState& x) {
  return AirframeDerivatives(model, x[kAlpha], x[kQ], x[kTheta], x[kMach], x[kH], x[kDelta]);
}

}  // namespace

double CommandedFin(const AirframeModel&, const PlantState& x, const ControlInput& u) {
  if (u.mode == ControlInput::Mode::kThreeLoop) return FinCommand(u.gains, x[kXi], x[kQ]);
  return u.fin_command;
}

PlantState ClosedLoopDerivative(const AirframeModel& model, const PlantState& x,
                                const ControlInput& u) {
  return Derivative(model, x, u, Rates(model, x));
}

namespace {

// Classical RK4; input_at(c) is the control input at stage time t + c h.
template <typename InputAt>
void Rk4(const AirframeModel& model, const InputAt& input_at, double h, PlantState& x) {
  PlantState k1 = ClosedLoopDerivative(model, x, input_at(0.0));
  PlantState tmp;
  for (int i = 0; i < kStateSize; ++i) tmp[i] = x[i] + 0.5 * h * k1[i];
  PlantState k2 = ClosedLoopDerivative(model, tmp, input_at(0.5));
  for (int i = 0; i < kStateSize; ++i) tmp[i] = x[i] + 0.5 * h * k2[i];
  PlantState k3 = ClosedLoopDerivative(model, tmp, input_at(0.5));
  for (int i = 0; i < kStateSize; ++i) tmp[i] = x[i] + h * k3[i];
  PlantState k4 = ClosedLoopDerivative(model, tmp, input_at(1.0));
  for (int i = 0; i < kStateSize; ++i) {
    x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  }
}

}  // namespace

void Rk4Step(const AirframeModel& model, const ControlInput& u, double h, PlantState& x) {
  Rk4(model, [&](double) -> const ControlInput& { return u; }, h, x);
}

void Rk4Step(const AirframeModel& model, const ControlInput& u, double t, double h,
             const FinOffsetAt& fin_offset_at, PlantState& x) {
  ControlInput stage = u;
  Rk4(model,
      [&](double c) -> const ControlInput& {
        stage.fin_offset = fin_offset_at(t + c * h);
        return stage;
      },
      h, x);
}

void AdvanceClosedLoop(const AirframeModel& model, const ControlInput& u, double dt,
                       int substeps, PlantState& x) {
  const double h = dt / substeps;
  for (int i = 0; i < substeps; ++i) Rk4Step(model, u, h, x);
}

}  // namespace aeropilot::sim
