// The closed loop's loop-breaking hooks (what the margin trials need).
#include "server/sim/closed_loop.h"

#include <vector>

#include <gtest/gtest.h>


namespace aeropilot::sim {
namespace {

PlantState Start() {
  PlantState x{};
  x[kAlpha] = 0.05;
  x[kTheta] = 0.05;
  x[kMach] = 3.0;
  x[kH] = 8000.0;
  x[kXi] = 0.01;
  return x;
}

ControlInput ThreeLoop() {
  ControlInput u;
  u.gains = {1.2, 0.01, 5, -0.25};
  u.az_cmd = 100.0;
  return u;
}

TEST(ClosedLoop, AConstantFinOffsetAtIsTheFixedOffsetStep) {
  const AirframeModel model;
  ControlInput fixed = ThreeLoop();
  fixed.loop_gain = 0.3;
  fixed.fin_offset = 0.02;
  PlantState a = Start(), b = Start();
  for (int i = 0; i < 50; ++i) {
    Rk4Step(model, fixed, 0.002, a);
    Rk4Step(model, fixed, i * 0.002, 0.002, [](double) { return 0.02; }, b);
  }
  EXPECT_EQ(a, b);  // bit for bit
}

TEST(ClosedLoop, TheFinOffsetIsReadAtTheFourStageTimes) {
  const AirframeModel model;
  std::vector<double> asked;
  PlantState x = Start();
  Rk4Step(model, ThreeLoop(), 0.5, 0.004, [&](double t) {
    asked.push_back(t);
    return 0.0;
  }, x);
  EXPECT_EQ(asked, (std::vector<double>{0.5, 0.5 + 0.5 * 0.004, 0.5 + 0.5 * 0.004, 0.5 + 0.004}));
}

TEST(ClosedLoop, ATimeVaryingOffsetMovesTheFin) {
  const AirframeModel model;
  ControlInput cut = ThreeLoop();
  cut.loop_gain = 0.0;
  PlantState still = Start(), pushed = Start();
  for (int i = 0; i < 20; ++i) {
    Rk4Step(model, cut, i * 0.001, 0.001, [](double) { return 0.0; }, still);
    Rk4Step(model, cut, i * 0.001, 0.001, [](double t) { return 2.0 * t; }, pushed);
  }
  EXPECT_EQ(still[kDelta], 0.0);  // the autopilot's command is cut from the actuator
  EXPECT_GT(pushed[kDelta], 0.0);
}

}  // namespace
}  // namespace aeropilot::sim
