// OU statistics against their definitions (MATLAB semantics).
#include <cmath>

#include <gtest/gtest.h>

#include "trainer/ddpg/ou_noise.h"

namespace aeropilot::ddpg {
namespace {

TEST(OuNoise, StationaryVarianceIsSigmaSquaredOverTwoTheta) {
  OuOptions o;
  o.theta = 0.15;
  o.sigma = {0.1};
  o.dt = 0.01;
  o.sigma_decay = 0.0;
  // 2000 independent processes, each run past 5 correlation times (1 / theta = 6.7 s).
  const int processes = 2000, steps = 5000;
  double sum = 0, sum2 = 0;
  for (int p = 0; p < processes; ++p) {
    OuNoise n(1, o, 1000 + p);
    for (int k = 0; k < steps; ++k) n.Sample();
    const double x = n.state()[0];
    sum += x;
    sum2 += x * x;
  }
  const double mean = sum / processes, var = sum2 / processes - mean * mean;
  const double continuous = 0.1 * 0.1 / (2 * 0.15);                 // 0.0333
  const double discrete = 0.1 * 0.1 * 0.01 / (1 - std::pow(1 - 0.15 * 0.01, 2));
  const double after = discrete * (1 - std::pow(1 - 0.15 * 0.01, 2 * steps));  // not yet stationary
  EXPECT_NEAR(mean, 0.0, 4 * std::sqrt(after / processes));
  // Sampling error of a variance over 2000 draws: about 3 %.
  EXPECT_NEAR(var, after, 0.1 * after);
  EXPECT_NEAR(discrete, continuous, 0.001 * continuous);
}

TEST(OuNoise, RevertsToTheMeanGeometricallyWithoutDiffusion) {
  OuOptions o;
  o.mean = 0.5;
  o.theta = 2.0;
  o.sigma = {0.0};
  o.dt = 0.01;
  OuNoise n(2, o, 1);
  n.set_state({1.5, -0.5});
  for (int k = 0; k < 100; ++k) n.Sample();
  const double f = std::pow(1 - 2.0 * 0.01, 100);
  EXPECT_NEAR(n.state()[0], 0.5 + 1.0 * f, 1e-12);
  EXPECT_NEAR(n.state()[1], 0.5 - 1.0 * f, 1e-12);
  n.Reset();
  EXPECT_EQ(n.state()[0], 0.5);
}

TEST(OuNoise, SigmaDecaysPerSampleDownToItsFloor) {
  OuOptions o;
  o.sigma = {0.1, 0.2};
  o.sigma_decay = 1e-2;
  o.sigma_min = 0.05;
  OuNoise n(2, o, 1);
  for (int k = 0; k < 10; ++k) n.Sample();
  EXPECT_NEAR(n.sigma()[0], 0.1 * std::pow(0.99, 10), 1e-12);
  EXPECT_NEAR(n.sigma()[1], 0.2 * std::pow(0.99, 10), 1e-12);
  for (int k = 0; k < 1000; ++k) n.Sample();
  EXPECT_DOUBLE_EQ(n.sigma()[0], 0.05);
}

TEST(OuNoise, FirstStepHasVarianceSigmaSquaredDt) {
  OuOptions o;
  o.sigma = {0.3};
  o.dt = 0.04;
  double sum2 = 0;
  const int n_draws = 20000;
  OuNoise n(1, o, 9);
  for (int i = 0; i < n_draws; ++i) {
    n.Reset();
    sum2 += std::pow(n.Sample()[0], 2);
  }
  EXPECT_NEAR(sum2 / n_draws, 0.3 * 0.3 * 0.04, 0.05 * 0.3 * 0.3 * 0.04);
}

TEST(OuNoise, RejectsBadOptionsNamingTheField) {
  OuOptions o;
  o.sigma = {0.1, 0.2, 0.3};
  try {
    OuNoise n(4, o, 1);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("noise.sigma"), std::string::npos);
  }
  o.sigma = {0.1};
  o.sigma_decay = 1.5;
  EXPECT_THROW(OuNoise(4, o, 1), std::invalid_argument);
}

TEST(OuNoise, SameSeedSameSequence) {
  OuOptions o;
  OuNoise a(3, o, 42), b(3, o, 42);
  for (int k = 0; k < 50; ++k) EXPECT_EQ(a.Sample(), b.Sample());
  const std::string saved = a.RngState();
  const auto x = a.state();
  const auto sigma = a.sigma();
  const auto next = a.Sample();
  OuNoise c(3, o, 7);
  c.SetRngState(saved);
  c.set_state(x);
  c.set_sigma(sigma);
  EXPECT_EQ(c.Sample(), next);
}

}  // namespace
}  // namespace aeropilot::ddpg
