#include "server/sim/reference_filter.h"

#include <gtest/gtest.h>

#include <cmath>

namespace aeropilot::sim {
namespace {

// Exact continuous step response of (b1 s + 1) / (a2 s^2 + a1 s + 1), whose
// poles are real here: y(t) = 1 + c1 e^{p1 t} + c2 e^{p2 t}.
double ContinuousStep(double t) {
  const double a2 = 0.009, a1 = 0.33, b1 = -0.0363;
  const double disc = std::sqrt(a1 * a1 - 4 * a2);
  const double p1 = (-a1 + disc) / (2 * a2), p2 = (-a1 - disc) / (2 * a2);
  // Residues of Y(s) = (b1 s + 1) / (a2 (s - p1)(s - p2) s) at p1, p2.
  const double c1 = (b1 * p1 + 1) / (a2 * p1 * (p1 - p2));
  const double c2 = (b1 * p2 + 1) / (a2 * p2 * (p2 - p1));
  return 1.0 + c1 * std::exp(p1 * t) + c2 * std::exp(p2 * t);
}

TEST(ReferenceFilterTest, ZohStepResponseEqualsContinuousAtSamples) {
  ReferenceFilter f(0.01);
  EXPECT_EQ(f.output(), 0.0);
  for (int k = 1; k <= 300; ++k) {
    const double y = f.Step(1.0);
    ASSERT_NEAR(y, ContinuousStep(0.01 * k), 1e-12) << "k = " << k;
  }
}

TEST(ReferenceFilterTest, SpecCheckValues) {
  ReferenceFilter f(0.01);
  // SPEC / reference README: -2.8773 % of a_zc at t = 0.01 s (the unstable zero).
  EXPECT_NEAR(f.Step(100.0), -2.8773, 5e-5);
  for (int k = 2; k <= 1000; ++k) f.Step(100.0);
  EXPECT_NEAR(f.output(), 100.0, 1e-9);  // unit DC gain
}

TEST(ReferenceFilterTest, ResetReturnsToZeroAndIsLinear) {
  ReferenceFilter f(0.01);
  for (int k = 0; k < 10; ++k) f.Step(50.0);
  const double y50 = f.output();
  f.Reset();
  EXPECT_EQ(f.output(), 0.0);
  for (int k = 0; k < 10; ++k) f.Step(100.0);
  EXPECT_NEAR(f.output(), 2.0 * y50, 1e-12);
}

}  // namespace
}  // namespace aeropilot::sim
