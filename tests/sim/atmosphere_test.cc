#include "server/sim/atmosphere.h"

#include <gtest/gtest.h>

namespace aeropilot::sim {
namespace {

struct CheckValue {
  double h, rho, a;
};

// SPEC check values (SI units).
TEST(AtmosphereTest, MatchesSpecCheckValues) {
  for (const CheckValue& c : {CheckValue{6000, 0.6597, 316.43}, CheckValue{10000, 0.4127, 299.46},
                              CheckValue{14000, 0.2268, 295.07}}) {
    const AtmosphereSample s = Isa1976(c.h);
    EXPECT_NEAR(s.density_kgm3, c.rho, 1e-4) << "h = " << c.h;
    EXPECT_NEAR(s.speed_of_sound_mps, c.a, 1e-2) << "h = " << c.h;
  }
  // The reference README quotes more digits at 10 and 14 km.
  EXPECT_NEAR(Isa1976(10000).density_kgm3, 0.41271, 1e-5);
  EXPECT_NEAR(Isa1976(14000).speed_of_sound_mps, 295.069, 1e-3);
}

TEST(AtmosphereTest, SeaLevelAndTropopause) {
  const AtmosphereSample s0 = Isa1976(0.0);
  EXPECT_DOUBLE_EQ(s0.temperature_k, 288.15);
  EXPECT_DOUBLE_EQ(s0.pressure_pa, 101325.0);
  EXPECT_NEAR(s0.density_kgm3, 1.225, 1e-3);
  // Continuous at 11 km, isothermal above it.
  const AtmosphereSample below = Isa1976(11000.0 - 1e-6), above = Isa1976(11000.0 + 1e-6);
  EXPECT_NEAR(below.pressure_pa, above.pressure_pa, 1e-3);
  EXPECT_DOUBLE_EQ(Isa1976(12000).temperature_k, 216.65);
  EXPECT_DOUBLE_EQ(Isa1976(13500).temperature_k, 216.65);
  EXPECT_LT(Isa1976(13000).density_kgm3, Isa1976(12000).density_kgm3);
}

}  // namespace
}  // namespace aeropilot::sim
