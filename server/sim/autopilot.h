// Three-loop acceleration autopilot (paper figure "Three-loop autopilot"):
//   xI_dot = K_I (K_A (K_DC a_zc - a_z) - q),   delta_c = K_g (xI - q).
#pragma once

#include <array>

namespace aeropilot::sim {

// Gains in the order used everywhere: (K_DC, K_A, K_I, K_g).
struct Gains {
  double k_dc = 0, k_a = 0, k_i = 0, k_g = 0;
  static Gains FromArray(const double* g) { return {g[0], g[1], g[2], g[3]}; }
  std::array<double, 4> ToArray() const { return {k_dc, k_a, k_i, k_g}; }
};

inline double IntegratorRate(const Gains& k, double az_cmd, double az, double q) {
  return k.k_i * (k.k_a * (k.k_dc * az_cmd - az) - q);
}

inline double FinCommand(const Gains& k, double x_i, double q) { return k.k_g * (x_i - q); }

}  // namespace aeropilot::sim
