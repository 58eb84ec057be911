#include "tools/gainfit/nelder_mead.h"

#include <gtest/gtest.h>

#include <cmath>

namespace aeropilot::tools {
namespace {

TEST(NelderMeadTest, FindsTheRosenbrockMinimum) {
  int calls = 0;
  auto rosen = [&](const std::vector<double>& x) {
    ++calls;
    return 100 * std::pow(x[1] - x[0] * x[0], 2) + std::pow(1 - x[0], 2);
  };
  const auto r = NelderMead(rosen, {-1.2, 1.0}, {0.5, 0.5}, 5000, 1e-14);
  EXPECT_NEAR(r.x[0], 1.0, 1e-3);
  EXPECT_NEAR(r.x[1], 1.0, 2e-3);
  EXPECT_LT(r.f, 1e-6);
  EXPECT_EQ(r.evaluations, calls);
}

TEST(NelderMeadTest, RespectsTheEvaluationBudget) {
  auto bowl = [](const std::vector<double>& x) { return x[0] * x[0] + x[1] * x[1] + x[2] * x[2]; };
  const auto r = NelderMead(bowl, {3, 3, 3}, {1, 1, 1}, 40, 0.0);
  EXPECT_LE(r.evaluations, 40 + 4);  // a shrink may finish its sweep
  EXPECT_LT(r.f, 27.0);
}

}  // namespace
}  // namespace aeropilot::tools
