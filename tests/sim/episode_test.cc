#include "server/sim/episode.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "server/sim/initial_state.h"
#include "server/sim/observation.h"
#include "server/sim/options.h"

namespace aeropilot::sim {
namespace {

const double kGoodGains[4] = {1.2, 0.01, 5, -0.25};

EpisodeConfig Config(uint64_t seed) {
  EpisodeRequest r;
  r.seed = seed;
  return ResolveEpisodeConfig(r, 0);
}

TEST(EpisodeTest, InitialStateIsLevelFlightAtRest) {
  Episode ep;
  EpisodeConfig c = Config(3);
  ep.Reset(c);
  const EpisodeSnapshot s = ep.Snapshot();
  EXPECT_EQ(s.alpha, c.alpha0_rad);
  EXPECT_EQ(s.theta, c.alpha0_rad);
  EXPECT_EQ(s.q, 0.0);
  EXPECT_EQ(s.delta, 0.0);
  EXPECT_EQ(s.delta_dot, 0.0);
  EXPECT_EQ(s.x_i, 0.0);
  EXPECT_EQ(s.az_ref, 0.0);
  EXPECT_EQ(s.step, 0);
  double obs[kMaxObservationSize];
  ASSERT_EQ(ep.Observe(obs), 3);
  EXPECT_EQ(obs[0], c.alpha0_rad);
  EXPECT_EQ(obs[1], c.mach0);
  EXPECT_EQ(obs[2], c.h0_m);
}

TEST(EpisodeTest, SameSeedGivesBitIdenticalTrajectories) {
  Episode a, b;
  a.Reset(Config(11));
  b.Reset(Config(11));
  while (!a.done()) {
    const StepOutcome ra = a.Step(kGoodGains), rb = b.Step(kGoodGains);
    EXPECT_EQ(std::memcmp(&ra.reward, &rb.reward, sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(a.state().data(), b.state().data(), sizeof(PlantState)), 0);
  }
  EXPECT_TRUE(b.done());
  Episode c;
  c.Reset(Config(12));
  EXPECT_NE(c.config().mach0, a.config().mach0);
}

TEST(EpisodeTest, TruncatesAfterMaxSteps) {
  Episode ep;
  EpisodeConfig c = Config(1);
  c.max_steps = 7;
  ep.Reset(c);
  for (int k = 1; k <= 7; ++k) {
    const StepOutcome o = ep.Step(kGoodGains);
    EXPECT_EQ(o.truncated, k == 7);
    EXPECT_FALSE(o.terminated);
  }
  EXPECT_TRUE(ep.done());
  EXPECT_NEAR(ep.Snapshot().t, 0.07, 1e-15);
}

TEST(EpisodeTest, NonFiniteStateTerminatesWithFiniteReward) {
  Episode ep;
  EpisodeConfig c = Config(1);
  c.alpha0_rad = 0;
  c.mach0 = 3;
  c.h0_m = 10000;
  ep.Reset(c);
  // Destabilising gains (wrong K_g sign, maximal) blow the state up.
  const double bad[4] = {3, 0.05, 100, 2};
  StepOutcome o;
  int k = 0;
  while (!ep.done()) {
    o = ep.Step(bad);
    ++k;
  }
  ASSERT_TRUE(o.terminated) << "state stayed finite for " << k << " steps";
  EXPECT_FALSE(o.truncated);
  EXPECT_LT(k, 200);
  EXPECT_DOUBLE_EQ(o.reward, kDefaultDivergedStepReward * (200 - k + 1));
}

// The divergence rule of the options: the alpha limit ends the episode with
// the step's own (floored) reward plus the per-remaining-step charge; the
// floor bounds every step's reward; without the options (SPEC) the same gains
// fly on until the state stops being finite.
TEST(EpisodeTest, AlphaLimitTerminatesWithThePenaltyPerRemainingStep) {
  EpisodeConfig c = Config(1);
  c.alpha0_rad = 0;
  c.mach0 = 3;
  c.h0_m = 10000;
  const double bad[4] = {3, 0.05, 100, 2};
  Episode spec;
  spec.Reset(c);
  int spec_steps = 0;
  double max_alpha = 0;
  while (!spec.done()) {
    spec.Step(bad);
    ++spec_steps;
    if (std::isfinite(spec.state()[kAlpha])) max_alpha = std::max(max_alpha, std::abs(spec.state()[kAlpha]));
  }
  ASSERT_GT(max_alpha, 10 * kDegToRad);

  c.alpha_limit_rad = 10 * kDegToRad;
  c.reward_floor = -3.0;
  c.diverged_step_reward = -7.0;
  Episode ep;
  ep.Reset(c);
  StepOutcome o;
  int k = 0;
  while (!ep.done()) {
    o = ep.Step(bad);
    ++k;
    if (!o.terminated) {
      EXPECT_GE(o.reward, -3.0) << "step " << k;
      EXPECT_LE(std::abs(ep.state()[kAlpha]), 10 * kDegToRad);
    }
  }
  ASSERT_TRUE(o.terminated);
  EXPECT_FALSE(o.truncated);
  EXPECT_LT(k, spec_steps);
  EXPECT_GT(std::abs(ep.state()[kAlpha]), 10 * kDegToRad);
  EXPECT_TRUE(std::isfinite(ep.state()[kAlpha]));
  // The step's own reward lies in [floor, 0]; the rest is the charge.
  const double charge = -7.0 * (200 - k);
  EXPECT_LE(o.reward, charge);
  EXPECT_GE(o.reward, charge - 3.0);
}

// A step whose state stops being finite: charged diverged_step_reward for
// itself plus as much per remaining step, in the alpha-limit branch's order of
// operations (so a trainer's "floor, then floor per remaining step" agrees to
// the bit for any penalty); the steps before are floored.
TEST(EpisodeTest, NonFiniteStepChargesItselfAndTheRemainingSteps) {
  EpisodeConfig c = Config(1);
  c.alpha0_rad = 0;
  c.mach0 = 3;
  c.h0_m = 10000;
  c.reward_floor = -3.7;
  c.diverged_step_reward = -3.7;
  const double bad[4] = {3, 0.05, 100, 2};
  Episode ep;
  ep.Reset(c);
  StepOutcome o;
  int k = 0;
  while (!ep.done()) {
    o = ep.Step(bad);
    ++k;
    if (!o.terminated) EXPECT_GE(o.reward, -3.7) << "step " << k;
  }
  ASSERT_TRUE(o.terminated);
  EXPECT_FALSE(std::isfinite(ep.state()[kAlpha]) && std::isfinite(ep.state()[kDelta]) &&
               std::isfinite(ep.state()[kQ]));
  const double remaining = 200 - k;
  const double want = -3.7 + -3.7 * remaining;
  EXPECT_EQ(std::memcmp(&o.reward, &want, sizeof(double)), 0) << o.reward << " vs " << want;
}

// The observation and the initial state are the sim's one definition, used by
// Episode and by whoever flies a state without one.
TEST(EpisodeTest, ObservationAndInitialStateComeFromTheSimsFunctions) {
  Episode ep;
  const EpisodeConfig c = Config(8);
  ep.Reset(c);
  EXPECT_EQ(ep.state(), LevelFlightState(c.alpha0_rad, c.mach0, c.h0_m));
  for (int k = 0; k < 30; ++k) {
    ep.Step(kGoodGains);
    double obs[kMaxObservationSize];
    ASSERT_EQ(ep.Observe(obs), kGainsObservationSize);
    const GainsObservation g = ObserveGains(ep.state());
    for (int i = 0; i < kGainsObservationSize; ++i) EXPECT_EQ(obs[i], g[i]);
  }
  EXPECT_EQ(ObserveGains(ep.state())[0], ep.state()[kAlpha]);
  EXPECT_EQ(ObserveGains(ep.state())[1], ep.state()[kMach]);
  EXPECT_EQ(ObserveGains(ep.state())[2], ep.state()[kH]);
  EXPECT_EQ(static_cast<size_t>(kGainsObservationSize),
            ObservationSpace(ActionMode::kGains).size());
  const PlantState x = LevelFlightState(0.1, 3.0, 8000.0);
  EXPECT_EQ(x[kAlpha], 0.1);
  EXPECT_EQ(x[kTheta], 0.1);
  EXPECT_EQ(x[kQ], 0.0);
  EXPECT_EQ(x[kDelta], 0.0);
  EXPECT_EQ(x[kDeltaDot], 0.0);
  EXPECT_EQ(x[kXi], 0.0);
}

TEST(EpisodeTest, ActionsAreClippedToTheActionSpace) {
  Episode a, b;
  a.Reset(Config(5));
  b.Reset(Config(5));
  const double over[4] = {1.2, 0.01, 500, -0.25};
  const double clipped[4] = {1.2, 0.01, 100, -0.25};
  a.Step(over);
  b.Step(clipped);
  EXPECT_EQ(a.state(), b.state());
}

TEST(EpisodeTest, FinModeObservesSixAndTracksTheFinCommand) {
  Episode ep;
  EpisodeConfig c = Config(2);
  c.action_mode = ActionMode::kFin;
  ep.Reset(c);
  const double fin[1] = {0.05};
  for (int k = 0; k < 20; ++k) ep.Step(fin);
  EXPECT_NEAR(ep.state()[kDelta], 0.05, 1e-3);  // the actuator settled on delta_c
  double obs[kMaxObservationSize];
  ASSERT_EQ(ep.Observe(obs), 6);
  const EpisodeSnapshot s = ep.Snapshot();
  EXPECT_EQ(obs[1], s.q);
  EXPECT_EQ(obs[4], s.az);
  EXPECT_EQ(obs[5], s.az_ref);
  const double big[1] = {1.0};  // clipped to 30 deg
  for (int k = 0; k < 20; ++k) ep.Step(big);
  EXPECT_NEAR(ep.state()[kDelta], 30 * kDegToRad, 1e-3);
}

TEST(EpisodeTest, UnshapedTargetIsTheRawCommand) {
  Episode ep;
  EpisodeConfig c = Config(2);
  c.reward = RewardVariant::kUnshaped;
  c.command_mps2 = 80;
  ep.Reset(c);
  EXPECT_EQ(ep.Snapshot().az_ref, 80);
  ep.Step(kGoodGains);
  const EpisodeSnapshot s = ep.Snapshot();
  EXPECT_EQ(s.az_ref, 80);
}

TEST(EpisodeTest, RewardIsEq24AtTheEndOfTheStep) {
  Episode ep;
  ep.Reset(Config(4));
  const StepOutcome o = ep.Step(kGoodGains);
  const EpisodeSnapshot s = ep.Snapshot();
  const double e = (s.az - s.az_ref) / 100.0, r = s.delta_dot / 1.5;
  EXPECT_DOUBLE_EQ(o.reward, -e * e - 0.1 * r * r);
}

}  // namespace
}  // namespace aeropilot::sim
