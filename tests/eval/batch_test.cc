#include <atomic>
#include <cmath>

#include <gtest/gtest.h>

#include "server/eval/batch.h"
#include "server/eval/gain_policy.h"
#include "server/sim/options.h"

namespace aeropilot::eval {
namespace {

const std::string kTable =
    std::string(AEROPILOT_SOURCE_DIR) + "/server/eval/data/baseline_gains.csv";

std::vector<sim::EpisodeConfig> RobustnessConfigs(uint64_t seed, int n, double u) {
  std::vector<sim::EpisodeConfig> c(n);
  for (int i = 0; i < n; ++i) {
    c[i].alpha0_rad = 0;
    c[i].mach0 = 3;
    c[i].h0_m = 10000;
    c[i].aero_scale = DrawAeroScale(SeedFor(seed, i), u);
  }
  return c;
}

TEST(Robustness, DrawsAreBoundedAndDeterministicBySeed) {
  for (int i = 0; i < 100; ++i) {
    const auto s = DrawAeroScale(SeedFor(5, i), 0.4);
    for (double f : s) {
      EXPECT_GE(f, 0.6);
      EXPECT_LT(f, 1.4);
    }
  }
  EXPECT_EQ(DrawAeroScale(SeedFor(5, 3), 0.4), DrawAeroScale(SeedFor(5, 3), 0.4));
  EXPECT_NE(DrawAeroScale(SeedFor(5, 3), 0.4), DrawAeroScale(SeedFor(6, 3), 0.4));
  EXPECT_NE(SeedFor(5, 3), SeedFor(5, 4));
}

TEST(Robustness, SameSeedSameResultsWhateverTheThreadCount) {
  const ConstantGainPolicy p({1.2, 0.01, 5, -0.25});
  const auto configs = RobustnessConfigs(11, 40, 0.4);
  std::vector<EpisodeRun> a, b, c;
  ASSERT_TRUE(RunEpisodes(p, configs, 1, false, 1, nullptr, nullptr, &a));
  ASSERT_TRUE(RunEpisodes(p, configs, 1, false, 2, nullptr, nullptr, &b));
  ASSERT_TRUE(RunEpisodes(p, RobustnessConfigs(12, 40, 0.4), 1, false, 2, nullptr, nullptr, &c));
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].metrics.episode_return, b[i].metrics.episode_return);
  }
  EXPECT_NE(Summarise(a).median_return, Summarise(c).median_return);
}

TEST(Robustness, BaselineStaysStableUnderFortyPercent) {
  // SPEC: 98.5 % stable over 200 samples at alpha0 0, Mach 3, 10 km.
  const auto p = LoadBaselinePolicy(kTable).value();
  std::vector<EpisodeRun> runs;
  ASSERT_TRUE(RunEpisodes(*p, RobustnessConfigs(1, 200, 0.4), 1, false, 2, nullptr, nullptr, &runs));
  EXPECT_GE(Summarise(runs).fraction_stable, 0.95);
}

TEST(Evaluate, BaselineOverTheEnvelopeScoresLikeSpec) {
  // SPEC: median shaped return about -27 over 200 random envelope starts.
  // Medians of 200 starts scatter by +-4 from seed to seed (docs/eval.md);
  // 1000 starts pin it to about +-1 (5000 starts give -25.9).
  const auto p = LoadBaselinePolicy(kTable).value();
  std::vector<sim::EpisodeConfig> configs;
  for (int i = 0; i < 1000; ++i) configs.push_back(sim::ResolveEpisodeConfig({}, SeedFor(0, i)));
  std::vector<EpisodeRun> runs;
  ASSERT_TRUE(RunEpisodes(*p, configs, 1, false, 2, nullptr, nullptr, &runs));
  const BatchSummary s = Summarise(runs);
  EXPECT_GE(s.median_return, -27.5);
  EXPECT_GE(s.fraction_stable, 0.93);
  EXPECT_EQ(s.metrics.size(), 9u);
}

TEST(Evaluate, NominalBaselineEpisodeIsTheBestEpisodeOfThePaper) {
  // SPEC: the gain-scheduled design at alpha0 0, Mach 3, 6 km scores about -0.55.
  const auto p = LoadBaselinePolicy(kTable).value();
  sim::EpisodeConfig c;
  c.alpha0_rad = 0;
  c.mach0 = 3;
  c.h0_m = 6000;
  const EpisodeRun r = RunEpisode(*p, c, 1, true);
  EXPECT_TRUE(r.metrics.stable);
  EXPECT_NEAR(r.metrics.episode_return, -0.55, 0.15);  // -0.588 here
  EXPECT_DOUBLE_EQ(r.metrics.step.overshoot_pct, 0.0);     // the classical design's shape
  EXPECT_EQ(r.states.size(), 201u);
  EXPECT_EQ(r.gains.size(), 200u);
}

TEST(Evaluate, DivergingGainsAreUnstable) {
  const ConstantGainPolicy p({1.2, 0.01, 5, 0.5});  // K_g of the wrong sign
  sim::EpisodeConfig c;
  const EpisodeRun r = RunEpisode(p, c, 1, false);
  EXPECT_FALSE(r.metrics.stable);
}

EpisodeRun RunWith(double ret, bool terminated, double settling_s) {
  EpisodeRun r;
  r.metrics.episode_return = ret;
  r.metrics.terminated = terminated;
  r.metrics.stable = !terminated;
  r.metrics.step.settling_time_s = settling_s;
  return r;
}

TEST(Summarise, DivergedEpisodesAreCountedBesideTheMetricsNotInThem) {
  // Two flown episodes and two the sim terminated (charged, with absurd times).
  const std::vector<EpisodeRun> runs = {RunWith(-10, false, 0.5), RunWith(-20, false, 0.7),
                                        RunWith(-2000, true, 1e300), RunWith(-6e142, true, 1e300)};
  const BatchSummary s = Summarise(runs);
  EXPECT_EQ(s.episodes, 4u);
  EXPECT_EQ(s.diverged, 2u);
  EXPECT_DOUBLE_EQ(s.fraction_stable, 0.5);
  const MetricStats& ret = s.metrics[0];
  ASSERT_EQ(ret.metric, "episode_return");
  EXPECT_DOUBLE_EQ(ret.median, -15.0);
  EXPECT_DOUBLE_EQ(ret.worst, -20.0);
  EXPECT_DOUBLE_EQ(ret.mean, -15.0);
  const MetricStats& settle = s.metrics[4];
  ASSERT_EQ(settle.metric, "settling_time_s");
  EXPECT_DOUBLE_EQ(settle.worst, 0.7);
  // The headline median stays over every episode, charges included.
  EXPECT_DOUBLE_EQ(s.median_return, 0.5 * (-20.0 + -2000.0));
  // Nothing flown to the end: no statistics, still the count.
  const BatchSummary none = Summarise({RunWith(-2000, true, 1), RunWith(-1900, true, 1)});
  EXPECT_EQ(none.diverged, 2u);
  EXPECT_TRUE(std::isnan(none.metrics[0].median));
  EXPECT_TRUE(std::isnan(none.metrics[0].worst));
  EXPECT_DOUBLE_EQ(none.median_return, -1950.0);
}

TEST(ParallelFor, StopsHandingOutWork) {
  std::atomic<bool> stop{false};
  std::atomic<int> ran{0};
  const size_t n = ParallelFor(1000, 2, &stop, [&](size_t) {
    if (++ran == 10) stop = true;
  });
  EXPECT_LT(n, 1000u);
  EXPECT_GE(n, 10u);
}

}  // namespace
}  // namespace aeropilot::eval
