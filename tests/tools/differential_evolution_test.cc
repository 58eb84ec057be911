#include "tools/gainfit/differential_evolution.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tools/gainfit/nelder_mead.h"

namespace aeropilot::tools {
namespace {

// Rastrigin in 4 dimensions: global minimum 0 at the origin, a local
// minimum at every integer point.
double Rastrigin(const std::vector<double>& x) {
  double s = 10.0 * x.size();
  for (double v : x) s += v * v - 10.0 * std::cos(2 * M_PI * v);
  return s;
}

TEST(DifferentialEvolutionTest, FindsTheGlobalMinimumWhereTheSimplexStopsAtALocalOne) {
  const std::vector<double> start = {2.0, -2.0, 3.0, 1.0};
  const auto local = NelderMead(Rastrigin, start, {0.3, 0.3, 0.3, 0.3}, 4000, 1e-12);
  EXPECT_GT(local.f, 1.0);  // a local minimum
  DifferentialEvolutionOptions o;  // a small crossover suits a separable function
  o.population = 30;
  o.crossover = 0.2;
  o.weight = 0.5;
  o.max_evaluations = 8000;
  o.seed = 7;
  const auto global = DifferentialEvolution(Rastrigin, {-5, -5, -5, -5}, {5, 5, 5, 5}, {start}, o);
  EXPECT_LT(global.f, 1e-3);
  for (double v : global.x) EXPECT_NEAR(v, 0.0, 0.01);
  EXPECT_EQ(global.evaluations, 8000);
}

TEST(DifferentialEvolutionTest, TheSameSeedGivesTheSameResultAndTheInitialMemberCounts) {
  int calls = 0;
  auto bowl = [&](const std::vector<double>& x) {
    ++calls;
    return (x[0] - 0.3) * (x[0] - 0.3) + (x[1] + 0.2) * (x[1] + 0.2);
  };
  DifferentialEvolutionOptions o;
  o.max_evaluations = 100;
  const auto a = DifferentialEvolution(bowl, {-1, -1}, {1, 1}, {{0.3, -0.2}}, o);
  EXPECT_EQ(calls, 100);
  EXPECT_DOUBLE_EQ(a.f, 0.0);  // the initial member is the minimum and is never lost
  o.max_evaluations = 400;
  const auto b = DifferentialEvolution(bowl, {-1, -1}, {1, 1}, {}, o);
  const auto c = DifferentialEvolution(bowl, {-1, -1}, {1, 1}, {}, o);
  EXPECT_EQ(b.x, c.x);
  EXPECT_LT(b.f, 1e-4);
  // Outside the box: the members stay inside.
  for (double v : b.x) EXPECT_LE(std::abs(v), 1.0);
}

}  // namespace
}  // namespace aeropilot::tools
