// The episode stability verdict on the physics core (RunEpisode): a learnt
// actor that changes its gains every 10 control steps is stable on the
// project's evaluation starts, and the same actor past its critical loop gain
// is not. The synthetic cases are in oscillation_test.cc.
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "server/eval/checkpoint_policy.h"
#include "server/eval/episode_runner.h"
#include "server/sim/options.h"

namespace aeropilot::eval {
namespace {

const std::string kActor =
    std::string(AEROPILOT_SOURCE_DIR) + "/docs/data/policies/aeropilot_seed1_final_actor.apck";

// The wrapped policy's gains with K_g times `k`: delta_c = K_g (x_I - q), so
// this is the loop gain k of the paper's gain-margin trial, as an episode.
class LoopGainPolicy final : public GainPolicy {
 public:
  LoopGainPolicy(std::shared_ptr<const GainPolicy> inner, double k) : inner_(inner), k_(k) {}
  sim::Gains GainsFor(std::span<const double> observation) const override {
    sim::Gains g = inner_->GainsFor(observation);
    g.k_g *= k_;
    return g;
  }
  int decision_interval() const override { return inner_->decision_interval(); }
  std::string Label() const override { return "loop gain"; }

 private:
  std::shared_ptr<const GainPolicy> inner_;
  double k_;
};

// Start i of the project's evaluation set (docs/baselines.md) with the
// trainer's divergence rule.
sim::EpisodeConfig ProjectStart(int i) {
  sim::EpisodeRequest r;
  r.seed = 1000000 + i;
  r.alpha_limit_deg = 60;
  r.reward_floor = -10;
  r.diverged_step_reward = -10;
  return sim::ResolveEpisodeConfig(r, 0);
}

TEST(EpisodeStability, AnIntervalTenActorIsStableOnTheProjectStarts) {
  const auto actor = CheckpointGainPolicy::FromFile(kActor).value();
  ASSERT_EQ(actor->decision_interval(), 10);
  int stable = 0, terminated = 0;
  for (int i = 0; i < 200; ++i) {
    const EpisodeRun r = RunEpisode(*actor, ProjectStart(i), 10, false);
    stable += r.metrics.stable;
    terminated += r.metrics.terminated;
  }
  EXPECT_EQ(terminated, 0);
  EXPECT_GE(stable, 199);  // the verdict on the fin rate itself called 18 of these unstable
}

TEST(EpisodeStability, TheSameActorPastItsCriticalLoopGainIsUnstable) {
  // At 6 km (Mach 3, level) the actor's loop gain margin is about 15 dB: the
  // loop gain 4 flies a sound episode, 10 a fin limit cycle of several rad/s
  // that the growth test alone reads as sustained (interval 1) or growing
  // (interval 10): both unstable, at either interval.
  const auto actor = CheckpointGainPolicy::FromFile(kActor).value();
  sim::EpisodeRequest req;
  req.alpha0_deg = 0;
  req.mach0 = 3;
  req.h0_m = 6000;
  const sim::EpisodeConfig c = sim::ResolveEpisodeConfig(req, 0);
  for (int n : {1, 10}) {
    const EpisodeRun sound = RunEpisode(LoopGainPolicy(actor, 4.0), c, n, false);
    EXPECT_TRUE(sound.metrics.stable) << n;
    const EpisodeRun cycling = RunEpisode(LoopGainPolicy(actor, 10.0), c, n, false);
    EXPECT_FALSE(cycling.metrics.terminated) << n;
    EXPECT_GT(cycling.metrics.peak_abs_delta_rad, kEpisodeFinLimitRad) << n;
    EXPECT_FALSE(cycling.metrics.stable) << n;
  }
}

TEST(EpisodeStability, TheVerdictFlipsAtTheMarginTestsCriticalGain) {
  // The textbook gains at 6 km have GM 16.1 dB by the margin test (loop gain
  // 6.4, docs/eval.md): flown as an episode with K_g times 6.0 the fin-rate
  // oscillation (23 Hz) decays, times 6.4 it grows (about 0.3 /s) without
  // reaching the fin limit or the sim's termination: the growth test decides.
  sim::EpisodeRequest req;
  req.alpha0_deg = 0;
  req.mach0 = 3;
  req.h0_m = 6000;
  const sim::EpisodeConfig c = sim::ResolveEpisodeConfig(req, 0);
  for (int n : {1, 10}) {
    const EpisodeRun below = RunEpisode(ConstantGainPolicy({1.2, 0.01, 5, -0.25 * 6.0}), c, n, false);
    EXPECT_TRUE(below.metrics.stable) << n;
    const EpisodeRun above = RunEpisode(ConstantGainPolicy({1.2, 0.01, 5, -0.25 * 6.4}), c, n, false);
    EXPECT_FALSE(above.metrics.terminated) << n;
    EXPECT_LT(above.metrics.peak_abs_delta_rad, kEpisodeFinLimitRad) << n;
    EXPECT_FALSE(above.metrics.stable) << n;
  }
}

}  // namespace
}  // namespace aeropilot::eval
