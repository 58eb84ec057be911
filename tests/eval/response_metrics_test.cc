// The step metrics against their definitions on signals whose answers are
// known in closed form.
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "server/eval/response_metrics.h"

namespace aeropilot::eval {
namespace {

struct Signal {
  std::vector<double> t, y;
};

template <typename F>
Signal Sample(F f, double dt, double t_end) {
  Signal s;
  for (int i = 0; i * dt <= t_end + 1e-12; ++i) {
    s.t.push_back(i * dt);
    s.y.push_back(f(i * dt));
  }
  return s;
}

TEST(StepMetrics, FirstOrderLag) {
  const double tau = 0.2, cmd = 100.0;
  const Signal s = Sample([&](double t) { return cmd * (1 - std::exp(-t / tau)); }, 1e-4, 3.0);
  const StepResponseMetrics m = ComputeStepMetrics(s.t, s.y, cmd);
  EXPECT_NEAR(m.rise_time_s, tau * std::log(9.0), 1e-4);
  EXPECT_NEAR(m.settling_time_s, tau * std::log(1.0 / kSettlingBand), 2e-4);
  EXPECT_DOUBLE_EQ(m.overshoot_pct, 0.0);
  EXPECT_DOUBLE_EQ(m.undershoot_pct, 0.0);
  EXPECT_LT(m.steady_state_error_pct, 1e-3);
}

TEST(StepMetrics, UnderdampedSecondOrderOvershoot) {
  const double zeta = 0.5, wn = 10.0, cmd = 50.0;
  const double wd = wn * std::sqrt(1 - zeta * zeta), phi = std::acos(zeta);
  const Signal s = Sample(
      [&](double t) {
        return cmd * (1 - std::exp(-zeta * wn * t) * std::sin(wd * t + phi) /
                              std::sqrt(1 - zeta * zeta));
      },
      1e-4, 4.0);
  const StepResponseMetrics m = ComputeStepMetrics(s.t, s.y, cmd);
  EXPECT_NEAR(m.overshoot_pct, 100.0 * std::exp(-zeta * M_PI / std::sqrt(1 - zeta * zeta)), 1e-3);
  EXPECT_DOUBLE_EQ(m.undershoot_pct, 0.0);
}

TEST(StepMetrics, UndershootSteadyErrorAndNeverSettling) {
  // A non-minimum-phase dip to -20 then a settle at 80 (20 % short).
  const double cmd = 100.0;
  const Signal s = Sample(
      [&](double t) { return t < 0.1 ? -200.0 * t : -20.0 + 100.0 * (1 - std::exp(-(t - 0.1) / 0.05)); },
      1e-3, 2.0);
  const StepResponseMetrics m = ComputeStepMetrics(s.t, s.y, cmd);
  EXPECT_NEAR(m.undershoot_pct, 20.0, 1e-9);
  EXPECT_NEAR(m.steady_state_error_pct, 20.0, 1e-6);
  EXPECT_EQ(m.settling_time_s, std::numeric_limits<double>::infinity());
  EXPECT_EQ(m.rise_time_s, std::numeric_limits<double>::infinity());  // never gets 90 % of the way
}

TEST(StepMetrics, DownwardStepFromAboveTheCommand) {
  // Starting at 200 and decaying to 100: the approach is downward, so
  // falling below 100 is overshoot and rising above 200 would be undershoot.
  const Signal s = Sample([&](double t) { return 100.0 + 100.0 * std::exp(-t / 0.1) - (t > 0.5 ? 5.0 : 0.0); },
                          1e-3, 1.0);
  const StepResponseMetrics m = ComputeStepMetrics(s.t, s.y, 100.0);
  EXPECT_NEAR(m.rise_time_s, 0.1 * std::log(9.0), 2e-3);
  EXPECT_NEAR(m.overshoot_pct, 5.0 - 100.0 * std::exp(-10.0), 1e-3);  // deepest at t = 1
  EXPECT_DOUBLE_EQ(m.undershoot_pct, 0.0);
}

}  // namespace
}  // namespace aeropilot::eval
