// The per-episode search constrained to stable episodes (--stable-only of
// aeropilot-gain-fit) on a training start whose unconstrained optimum swings
// the fin beyond 90 deg (docs/data/runs/levers/gain_fit_train_200_rows.json).
#include "tools/gainfit/per_episode_search.h"

#include <gtest/gtest.h>

#include "server/eval/episode_runner.h"
#include "server/eval/gain_policy.h"
#include "server/sim/options.h"

namespace aeropilot::tools {
namespace {

// Start 55 of the pre-training table (env seed 3000055) with the evaluator's
// divergence rule, as the committed fit was judged.
sim::EpisodeConfig Start() {
  sim::EpisodeRequest r;
  r.seed = 3000055;
  r.alpha_limit_deg = 60;
  r.reward_floor = -10;
  r.diverged_step_reward = -10;
  return sim::ResolveEpisodeConfig(r, 0);
}

bool EvaluatorCallsStable(const sim::EpisodeConfig& start, const std::array<double, 4>& g) {
  const eval::ConstantGainPolicy policy(sim::Gains::FromArray(g.data()));
  return eval::RunEpisode(policy, start, 1, false).metrics.stable;
}

PerEpisodeOptimum Search(bool stable_only) {
  PerEpisodeSearchOptions o;  // a low budget: a quick test, not the bound
  o.simplex_evaluations = 60;
  o.de_evaluations = 120;
  o.polish_evaluations = 30;
  o.de_seed = 55;
  o.stable_only = stable_only;
  // From that fit's best single vector, the textbook vector in the population.
  return SearchEpisodeGains(Start(), SearchFromGains({1.0238, 0.011539, 6.4911, -0.31577}),
                            SearchFromGains({1.2, 0.01, 5, -0.25}), o);
}

TEST(PerEpisodeSearch, StableOnlyFindsAStableOptimumNoBetterThanTheUnconstrainedOne) {
  const sim::EpisodeConfig start = Start();
  // The committed fit's optimum there (return -19.06) is unstable: the premise.
  const std::array<double, 4> committed = {1.0740380624630594, 0.05013797644378823,
                                           1.7840209093330832, -0.29454473749081284};
  ASSERT_FALSE(EvaluatorCallsStable(start, committed));

  const PerEpisodeOptimum free = Search(false);
  const PerEpisodeOptimum stable = Search(true);
  EXPECT_FALSE(free.stable) << "the low-budget unconstrained optimum is unstable too";
  EXPECT_FALSE(EvaluatorCallsStable(start, free.gains));

  EXPECT_TRUE(stable.stable);
  EXPECT_TRUE(EvaluatorCallsStable(start, stable.gains));
  EXPECT_DOUBLE_EQ(stable.episode_return, ConstantGainReturn(start, stable.gains));
  EXPECT_LE(stable.episode_return, free.episode_return);
  EXPECT_LT(stable.peak_abs_delta_rad, eval::kEpisodeFinLimitRad);
}

TEST(PerEpisodeSearch, UnconstrainedResultIsItsOwnReturn) {
  const PerEpisodeOptimum free = Search(false);
  EXPECT_DOUBLE_EQ(free.episode_return, ConstantGainReturn(Start(), free.gains));
  EXPECT_GE(free.episode_return, free.simplex_return);
  EXPECT_GE(free.episode_return, free.global_return);
}

}  // namespace
}  // namespace aeropilot::tools
