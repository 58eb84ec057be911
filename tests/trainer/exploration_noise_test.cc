// Exploration noise against its definitions: OU (MATLAB semantics) and
// i.i.d. Gaussian, and the global sigma schedule.
#include <cmath>

#include <gtest/gtest.h>

#include "trainer/ddpg/exploration_noise.h"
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

TEST(OuNoise, WithoutDiffusionItStaysAtTheMean) {
  OuOptions o;
  o.mean = 0.5;
  o.theta = 2.0;
  o.sigma = {0.0};
  OuNoise n(2, o, 1);
  for (int k = 0; k < 100; ++k) n.Sample();
  EXPECT_EQ(n.state(), (std::vector<double>{0.5, 0.5}));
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
  for (int i = 0; i < n_draws; ++i) {
    OuNoise n(1, o, 9 + i);
    sum2 += std::pow(n.Sample()[0], 2);
  }
  EXPECT_NEAR(sum2 / n_draws, 0.3 * 0.3 * 0.04, 0.05 * 0.3 * 0.3 * 0.04);
}

TEST(ScheduledSigma, DecaysWithEnvStepsDownToTheFloorPerDimension) {
  OuOptions o;
  o.sigma = {0.1, 0.4};
  o.sigma_decay = 1e-3;
  o.sigma_min = 0.05;
  EXPECT_EQ(ScheduledSigma(o, 2, 0), (std::vector<double>{0.1, 0.4}));
  const std::vector<double> s = ScheduledSigma(o, 2, 100);
  EXPECT_NEAR(s[0], 0.1 * std::pow(0.999, 100), 1e-15);
  EXPECT_NEAR(s[1], 0.4 * std::pow(0.999, 100), 1e-15);
  EXPECT_EQ(ScheduledSigma(o, 2, 100000), (std::vector<double>{0.05, 0.05}));
  o.sigma = {0.2};
  EXPECT_EQ(ScheduledSigma(o, 3, 0), (std::vector<double>{0.2, 0.2, 0.2}));
}

TEST(ExplorationNoise, OuTypeIsTheOuProcess) {
  OuOptions o;
  o.sigma = {0.2};
  ExplorationNoise e(NoiseType::kOu, 2, o, 5);
  OuNoise n(2, o, 5);
  for (int k = 0; k < 20; ++k) {
    e.set_sigma({0.2, 0.2});
    n.set_sigma({0.2, 0.2});
    EXPECT_EQ(e.Sample(), n.Sample());
  }
}

TEST(ExplorationNoise, GaussianIsIidWithTheScheduledSigma) {
  OuOptions o;
  o.sigma = {0.3, 0.05};
  o.mean = 5.0;   // OU only
  o.theta = 1.0;  // OU only
  ExplorationNoise e(NoiseType::kGaussian, 2, o, 11);
  const int n = 40000;
  double sum[2] = {0, 0}, sum2[2] = {0, 0}, lag[2] = {0, 0}, prev[2] = {0, 0};
  for (int k = 0; k < n; ++k) {
    const std::vector<double>& x = e.Sample();
    for (int i = 0; i < 2; ++i) {
      sum[i] += x[i];
      sum2[i] += x[i] * x[i];
      lag[i] += x[i] * prev[i];
      prev[i] = x[i];
    }
  }
  const double sigma[2] = {0.3, 0.05};
  for (int i = 0; i < 2; ++i) {
    const double var = sigma[i] * sigma[i];
    EXPECT_NEAR(sum[i] / n, 0.0, 4 * sigma[i] / std::sqrt(n));  // zero mean, not noise.mean
    EXPECT_NEAR(sum2[i] / n, var, 0.03 * var);
    EXPECT_NEAR(lag[i] / n / var, 0.0, 0.03);  // uncorrelated in time (OU would be ~1)
  }
  // set_sigma scales the next draws; the same seed gives the same draws.
  ExplorationNoise a(NoiseType::kGaussian, 2, o, 3), b(NoiseType::kGaussian, 2, o, 3);
  a.set_sigma({0.6, 0.1});
  const std::vector<double> xa = a.Sample(), xb = b.Sample();
  EXPECT_DOUBLE_EQ(xa[0], 2 * xb[0]);
  EXPECT_DOUBLE_EQ(xa[1], 2 * xb[1]);
  ExplorationNoise zero(NoiseType::kGaussian, 1, o, 3);
  zero.set_sigma({0.0});
  EXPECT_EQ(zero.Sample()[0], 0.0);
}

}  // namespace
}  // namespace aeropilot::ddpg
