// Aerodynamic polynomials of the tail-controlled airframe (paper Eq. 16,
// Table 2). alpha and delta are in radians inside the polynomials.
#pragma once

#include <array>

namespace aeropilot::sim {

inline constexpr int kAeroCoefficientCount = 9;
// Multiplicative factors in the order a_a a_n b_n c_n d_n a_m b_m c_m d_m.
using AeroScale = std::array<double, kAeroCoefficientCount>;
inline constexpr AeroScale kUnitAeroScale = {1, 1, 1, 1, 1, 1, 1, 1, 1};
inline constexpr const char* kAeroCoefficientNames[kAeroCoefficientCount] = {
    "a_a", "a_n", "b_n", "c_n", "d_n", "a_m", "b_m", "c_m", "d_m"};

struct AeroCoefficients {
  double a_a = 0.3;
  double a_n = 19.373, b_n = -31.023, c_n = -9.717, d_n = -1.948;
  double a_m = 40.44, b_m = -64.015, c_m = 2.922, d_m = -11.803;

  // The nominal Table-2 values, each multiplied by its factor.
  static AeroCoefficients Scaled(const AeroScale& scale);
};

struct AeroForces {
  double c_a;  // axial force coefficient (C_A = a_a)
  double c_n;  // normal force coefficient
  double c_m;  // pitching moment coefficient
};

AeroForces EvaluateAero(const AeroCoefficients& k, double alpha_rad, double mach,
                        double delta_rad);

}  // namespace aeropilot::sim
