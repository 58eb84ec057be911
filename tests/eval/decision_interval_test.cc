// The evaluator's verdicts for a policy that changes its gains every 10
// control steps, on the physics core: the episode verdict (RunEpisode) calls
// a learnt interval-10 actor stable on the project's evaluation starts and
// the same actor past its critical loop gain unstable; the margin trials
// (ComputeMargins) read its nominal run as stable and its PM from the loop's
// oscillation, not from the decision rate. Synthetic cases: oscillation_test.cc.
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "nn/checkpoint_limits.h"
#include "nn/file_bytes.h"
#include "server/eval/checkpoint_policy.h"
#include "server/eval/episode_runner.h"
#include "server/eval/margins.h"
#include "server/sim/options.h"

namespace aeropilot::eval {
namespace {

const std::string kActor =
    std::string(AEROPILOT_SOURCE_DIR) + "/docs/data/policies/aeropilot_seed1_final_actor.apck";

// A committed checkpoint as the eval server reads it (its default limits).
std::shared_ptr<const CheckpointGainPolicy> LoadActor(const std::string& path) {
  const nn::CheckpointLimits limits;
  const std::string bytes = nn::ReadFileBytes(path, limits.max_bytes).value();
  return CheckpointGainPolicy::FromBytes(bytes, path, limits).value();
}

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
  const auto actor = LoadActor(kActor);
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
  const auto actor = LoadActor(kActor);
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

TEST(IntervalTenMargins, TheNominalRunIsStableAndThePmIsTheLoops) {
  // Default-recipe actors of docs/data/runs (interval 10). With delta_dot
  // averaged over one control step only, the gain changes' 10 Hz train made
  // seed 5's nominal run "unstable" at 10 km (GM = PM = 0) and put f at the
  // decision rate for seed 1 at 8 km (PM 136.7 deg against a linear 67.4).
  struct Case {
    const char* seed;
    double h;
  };
  for (const Case c : {Case{"seed5", 10000}, Case{"seed1", 8000}}) {
    const auto actor = LoadActor(std::string(AEROPILOT_SOURCE_DIR) + "/docs/data/runs/aeropilot/" +
                                 c.seed + "/final_actor.apck");
    MarginOptions o;
    o.decision_interval = actor->decision_interval();
    ASSERT_EQ(o.decision_interval, 10);
    const HeightMarginResult m = ComputeMargins(*actor, c.h, o);
    ASSERT_TRUE(m.linear_ok) << c.seed;
    EXPECT_TRUE(m.nominal_stable) << c.seed;
    EXPECT_NEAR(m.gm_db, m.linear.margins.gm_db, 3.0) << c.seed;
    EXPECT_TRUE(m.pm_reliable) << c.seed << ": " << m.pm_unreliable_reason;
    EXPECT_NEAR(m.pm_deg, m.linear.margins.pm_deg, 10.0) << c.seed;
    EXPECT_LT(m.oscillation_hz, 9.0) << c.seed;
    EXPECT_TRUE(m.gm_pass && m.pm_pass) << c.seed;
  }
}

}  // namespace
}  // namespace aeropilot::eval
