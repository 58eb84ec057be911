// The learning-rate schedule's factor against its formula at the start, the
// midpoint, the end and past the horizon.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "trainer/ddpg/learning_rate_schedule.h"

namespace aeropilot::ddpg {
namespace {

LearningRateSchedule Schedule(LearningRateScheduleKind kind, double final_fraction, int64_t horizon) {
  LearningRateSchedule s;
  s.kind = kind;
  s.final_fraction = final_fraction;
  s.horizon_updates = horizon;
  return s;
}

TEST(LearningRateSchedule, ConstantIsOneThroughout) {
  const LearningRateSchedule s = Schedule(LearningRateScheduleKind::kConstant, 0.1, 1000);
  for (int64_t u : {0, 500, 1000, 5000}) EXPECT_EQ(s.Fraction(u), 1.0) << u;
}

TEST(LearningRateSchedule, LinearFallsToTheFinalFractionAtTheHorizon) {
  const LearningRateSchedule s = Schedule(LearningRateScheduleKind::kLinear, 0.2, 1000);
  EXPECT_DOUBLE_EQ(s.Fraction(0), 1.0);
  EXPECT_DOUBLE_EQ(s.Fraction(250), 1.0 - 0.8 * 0.25);  // 0.8
  EXPECT_DOUBLE_EQ(s.Fraction(500), 0.6);               // (1 + f) / 2
  EXPECT_DOUBLE_EQ(s.Fraction(1000), 0.2);
  EXPECT_DOUBLE_EQ(s.Fraction(1001), 0.2);  // stays at its end
  EXPECT_DOUBLE_EQ(s.Fraction(100000), 0.2);
}

TEST(LearningRateSchedule, CosineFollowsTheHalfCosine) {
  const LearningRateSchedule s = Schedule(LearningRateScheduleKind::kCosine, 0.1, 800);
  EXPECT_DOUBLE_EQ(s.Fraction(0), 1.0);
  EXPECT_DOUBLE_EQ(s.Fraction(200), 0.1 + 0.9 * 0.5 * (1.0 + std::cos(std::numbers::pi / 4)));  // 0.868
  EXPECT_NEAR(s.Fraction(400), 0.55, 1e-15);  // (1 + f) / 2
  EXPECT_NEAR(s.Fraction(800), 0.1, 1e-15);
  EXPECT_NEAR(s.Fraction(2000), 0.1, 1e-15);
  // Flat at both ends, steepest in the middle: it stays above the line before
  // the midpoint and below it after.
  const LearningRateSchedule line = Schedule(LearningRateScheduleKind::kLinear, 0.1, 800);
  EXPECT_GT(s.Fraction(200), line.Fraction(200));
  EXPECT_LT(s.Fraction(600), line.Fraction(600));
}

TEST(LearningRateSchedule, NoHorizonMeansItsEndAtOnce) {
  EXPECT_DOUBLE_EQ(Schedule(LearningRateScheduleKind::kLinear, 0.3, 0).Fraction(0), 0.3);
  EXPECT_NEAR(Schedule(LearningRateScheduleKind::kCosine, 0.3, 0).Fraction(0), 0.3, 1e-15);
}

}  // namespace
}  // namespace aeropilot::ddpg
