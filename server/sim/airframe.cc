#include "server/sim/airframe.h"

#include <cmath>

#include "server/sim/atmosphere.h"

namespace aeropilot::sim {

AirframeRates AirframeDerivatives(const AirframeModel& model, double alpha, double q,
                                  double theta, double mach, double h, double delta) {
  const AirframeParams& p = model.params;
  const AtmosphereSample atm = Isa1976(h);
  const double a = atm.speed_of_sound_mps;
  const double v = mach * a;
  const double qbar_s = 0.5 * atm.density_kgm3 * v * v * p.s_ref_m2;
  const AeroForces f = EvaluateAero(model.aero, alpha, mach, delta);
  const double c_a = model.ca_sign * f.c_a;
  const double gamma = theta - alpha;
  const double sin_a = std::sin(alpha), cos_a = std::cos(alpha);

  AirframeRates r;
  r.alpha_dot = qbar_s / (p.mass_kg * v) * (f.c_n * cos_a - c_a * sin_a) +
                p.g_mps2 / v * std::cos(gamma) + q;
  r.q_dot = qbar_s * p.d_ref_m / p.iyy_kgm2 * f.c_m;
  r.theta_dot = q;
  r.mach_dot = qbar_s / (p.mass_kg * a) * (f.c_n * sin_a + c_a * cos_a) -
               p.g_mps2 / a * std::sin(gamma);
  r.h_dot = v * std::sin(gamma);
  r.az = v * (q - r.alpha_dot);  // V * gamma_dot, gamma_dot = theta_dot - alpha_dot
  return r;
}

double NormalAcceleration(const AirframeModel& model, const PlantState& x) {
  return AirframeDerivatives(model, x[kAlpha], x[kQ], x[kTheta], x[kMach], x[kH], x[kDelta]).az;
}

double ActuatorAcceleration(const ActuatorParams& p, double delta, double delta_dot,
                            double delta_c) {
  const double w = p.omega_rad_s;
  return w * w * (delta_c - delta) - 2.0 * p.zeta * w * delta_dot;
}

}  // namespace aeropilot::sim
