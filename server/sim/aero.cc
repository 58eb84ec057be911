#include "server/sim/aero.h"

#include <cmath>

namespace aeropilot::sim {

AeroCoefficients AeroCoefficients::Scaled(const AeroScale& s) {
  AeroCoefficients k;
  k.a_a *= s[0];
  k.a_n *= s[1];
  k.b_n *= s[2];
  k.c_n *= s[3];
  k.d_n *= s[4];
  k.a_m *= s[5];
  k.b_m *= s[6];
  k.c_m *= s[7];
  k.d_m *= s[8];
  return k;
}

AeroForces EvaluateAero(const AeroCoefficients& k, double alpha, double mach, double delta) {
  const double a3 = alpha * alpha * alpha;
  const double a_abs_a = alpha * std::fabs(alpha);
  return {
      k.a_a,
      k.a_n * a3 + k.b_n * a_abs_a + k.c_n * (2.0 - mach / 3.0) * alpha + k.d_n * delta,
      k.a_m * a3 + k.b_m * a_abs_a + k.c_m * (-7.0 + 8.0 * mach / 3.0) * alpha + k.d_m * delta,
  };
}

}  // namespace aeropilot::sim
