#include "server/sim/airframe.h"

#include <gtest/gtest.h>

#include <cmath>

#include "server/sim/atmosphere.h"
#include "server/sim/closed_loop.h"

namespace aeropilot::sim {
namespace {

// a_z of the steady pull-up (alpha_dot = 0, q_dot = 0) at alpha, gamma = 0:
// the fin that zeroes C_M, then a_z = V q with q from alpha_dot = 0.
double TrimAz(const AirframeModel& m, double alpha, double mach, double h) {
  const AeroCoefficients& k = m.aero;
  const double delta =
      -(k.a_m * alpha * alpha * alpha + k.b_m * alpha * std::fabs(alpha) +
        k.c_m * (-7.0 + 8.0 * mach / 3.0) * alpha) / k.d_m;
  // alpha_dot is linear in q with unit slope: alpha_dot(q) = alpha_dot(0) + q.
  const double alpha_dot0 = AirframeDerivatives(m, alpha, 0.0, alpha, mach, h, delta).alpha_dot;
  const double q = -alpha_dot0;
  const AirframeRates r = AirframeDerivatives(m, alpha, q, alpha, mach, h, delta);
  EXPECT_NEAR(r.alpha_dot, 0.0, 1e-12);
  EXPECT_NEAR(r.q_dot, 0.0, 1e-9);
  return r.az;
}

TEST(AirframeTest, TrimAlphaFor100AtMach3And10kmIsAbout13Degrees) {
  const AirframeModel m;
  double lo = 0.0, hi = 40.0 * kDegToRad;  // a_z(trim) grows with alpha here
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (TrimAz(m, mid, 3.0, 10000.0) < 100.0 ? lo : hi) = mid;
  }
  EXPECT_NEAR(lo * kRadToDeg, 13.0, 0.5);
}


TEST(AirframeTest, SignFacts) {
  const AirframeModel m;
  // Level flight at alpha = 0, no fin: a_z = -g (gravity only).
  EXPECT_NEAR(AirframeDerivatives(m, 0, 0, 0, 3.0, 10000, 0).az, -9.8, 1e-12);
  // Positive alpha gives positive a_z; the fin force alone acts the wrong way
  // first (the non-minimum-phase blip: positive delta raises a_z at once).
  EXPECT_GT(AirframeDerivatives(m, 0.1, 0, 0.1, 3.0, 10000, 0).az, 0.0);
  EXPECT_GT(AirframeDerivatives(m, 0, 0, 0, 3.0, 10000, 0.05).az, -9.8);
}

TEST(AirframeTest, StaticallyUnstableNearZeroAlphaAboveMach26) {
  const AirframeModel m;
  const double eps = 1e-4;
  auto dcm = [&](double mach) {
    return (EvaluateAero(m.aero, eps, mach, 0).c_m - EvaluateAero(m.aero, -eps, mach, 0).c_m) /
           (2 * eps);
  };
  EXPECT_LT(dcm(2.4), 0.0);  // stable: restoring moment
  EXPECT_GT(dcm(2.8), 0.0);  // unstable
}

TEST(AirframeTest, PositiveFinStepGivesNonMinimumPhaseBlipThenNegativeAz) {
  const AirframeModel m;
  PlantState x{};
  x[kMach] = 3.0;
  x[kH] = 10000.0;
  ControlInput u;
  u.mode = ControlInput::Mode::kDirectFin;
  u.fin_command = 2.0 * kDegToRad;
  double az_max = -1e9, az_end = 0;
  for (int k = 0; k < 30; ++k) {
    AdvanceClosedLoop(m, u, 0.01, 5, x);
    az_end = NormalAcceleration(m, x);
    if (k < 3) az_max = std::max(az_max, az_end);
  }
  EXPECT_GT(az_max, -9.8);   // brief wrong-way blip from the fin force
  EXPECT_LT(az_end, -30.0);  // then the airframe turns the other way
}

TEST(AirframeTest, ActuatorIsSecondOrderWithUnitDcGain) {
  const ActuatorParams p;
  EXPECT_DOUBLE_EQ(ActuatorAcceleration(p, 0.1, 0.0, 0.1), 0.0);
  EXPECT_DOUBLE_EQ(ActuatorAcceleration(p, 0.0, 1.0, 0.0), -2.0 * 0.7 * 150.0);
  EXPECT_DOUBLE_EQ(ActuatorAcceleration(p, 0.0, 0.0, 1.0), 150.0 * 150.0);
}

TEST(AirframeTest, CaSignOptionFlipsAxialForceOnly) {
  AirframeModel m;
  const AirframeRates a = AirframeDerivatives(m, 0.1, 0.2, 0.1, 3.0, 9000, 0.01);
  m.ca_sign = -1.0;
  const AirframeRates b = AirframeDerivatives(m, 0.1, 0.2, 0.1, 3.0, 9000, 0.01);
  EXPECT_DOUBLE_EQ(a.q_dot, b.q_dot);
  EXPECT_NE(a.mach_dot, b.mach_dot);
  EXPECT_NE(a.alpha_dot, b.alpha_dot);
}

}  // namespace
}  // namespace aeropilot::sim
