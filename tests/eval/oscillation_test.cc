#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "server/eval/oscillation.h"

namespace aeropilot::eval {
namespace {

OscillationAnalysis Analyse(double sigma, double f, double amp, double drift_per_s,
                            double from = 0.5) {
  std::vector<double> t, s;
  for (int i = 0; i <= 3000; ++i) {
    const double ti = i * 1e-3;
    t.push_back(ti);
    s.push_back(amp * std::exp(sigma * ti) * std::sin(2 * M_PI * f * ti) + drift_per_s * ti);
  }
  OscillationOptions o;
  o.from_t = from;
  o.amplitude_floor = 1e-4;
  return AnalyseOscillation(t, s, o);
}

TEST(Oscillation, GrowingIsGrowingAndReadsItsFrequency) {
  const auto a = Analyse(0.3, 6.5, 0.01, 0.0);
  EXPECT_TRUE(a.growing);
  EXPECT_NEAR(a.growth_rate_per_s, 0.3, 0.02);
  EXPECT_NEAR(a.frequency_hz, 6.5, 0.02);
}

TEST(Oscillation, DecayingUnderADriftIsNotGrowing) {
  // A slow trim drift (SPEC: at 10 km the fin creeps as Mach falls) must not
  // read as divergence, and a decaying oscillation on top of it is stable.
  const auto a = Analyse(-0.5, 5.0, 0.1, 0.5);
  EXPECT_FALSE(a.growing);
  EXPECT_LT(a.growth_rate_per_s, -0.4);
  const auto drift_only = Analyse(0.0, 5.0, 0.0, 2.0);
  EXPECT_FALSE(drift_only.growing);
  EXPECT_EQ(drift_only.half_cycles, 0);
}

TEST(Oscillation, GrowingUnderADriftIsGrowing) {
  const auto a = Analyse(0.2, 20.0, 0.05, 3.0);
  EXPECT_TRUE(a.growing);
  EXPECT_NEAR(a.frequency_hz, 20.0, 0.1);
}

TEST(Oscillation, WigglesThatDieOutBeforeTheEndAreNotGrowing) {
  // A burst of growing ripple between 0.5 and 1.5 s, then quiet: with the
  // end-of-record rule it is a transient, without it growth.
  std::vector<double> t, s;
  for (int i = 0; i <= 3000; ++i) {
    const double ti = i * 1e-3;
    t.push_back(ti);
    s.push_back(ti > 0.5 && ti < 1.5 ? 0.01 * std::exp(ti) * std::sin(2 * M_PI * 4 * ti) : 0.0);
  }
  OscillationOptions o;
  o.from_t = 0.5;
  o.amplitude_floor = 1e-4;
  EXPECT_TRUE(AnalyseOscillation(t, s, o).growing);
  o.max_quiet_at_end_s = 0.3;
  EXPECT_FALSE(AnalyseOscillation(t, s, o).growing);
}

TEST(Oscillation, BelowTheFloorIsNoOscillation) {
  const auto a = Analyse(0.5, 8.0, 1e-6, 0.0);
  EXPECT_FALSE(a.growing);
  EXPECT_EQ(a.half_cycles, 0);
}

}  // namespace
}  // namespace aeropilot::eval
