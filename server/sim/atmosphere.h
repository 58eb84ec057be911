// ISA 1976 atmosphere below 20 km: 6.5 K/km lapse to 11 km, isothermal above.
// h is used directly (no geometric-to-geopotential conversion), as SPEC says.
#pragma once

namespace aeropilot::sim {

struct AtmosphereSample {
  double temperature_k;
  double pressure_pa;
  double density_kgm3;
  double speed_of_sound_mps;
};

// Valid for any finite h; above 20 km the isothermal layer is extrapolated.
AtmosphereSample Isa1976(double h_m);

}  // namespace aeropilot::sim
