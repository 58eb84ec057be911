// The divergence options (alpha_limit_deg, reward_floor,
// diverged_step_reward) through the env server: published by GetSpec,
// accepted by Reset over unary calls and Session streams, and deciding
// terminated and reward exactly as the trainer's own rule did before the
// rule moved into the sim.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "tests/env/env_test_util.h"

namespace aeropilot::env::testing {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The options a trainer with `divergence: {alpha_max_deg: L, penalty_per_step: P}` sends.
v1::EpisodeOptions TrainerOptions(uint64_t seed, uint32_t substeps, double limit_deg,
                                  double penalty) {
  v1::EpisodeOptions o = Options(seed);
  o.set_substeps(substeps);
  o.set_max_steps(200);
  o.set_alpha_limit_deg(limit_deg);
  o.set_reward_floor(-penalty);
  o.set_diverged_step_reward(-penalty);
  return o;
}

// What the trainer computed from a server without the options (trainer.cc
// before the rule moved into the sim, the loop after `const
// v1::EpisodeResult& r`), written out: `raw` is the result of step `steps`
// (1-based) of an episode of `max_steps`.
struct TrainerStep {
  double reward;
  bool diverged;
  bool truncated;
};
TrainerStep TrainerRule(const v1::EpisodeResult& raw, int steps, int max_steps, double limit_deg,
                        double penalty) {
  double reward = raw.reward();
  const double alpha = raw.state().alpha();
  bool diverged = raw.terminated() || !std::isfinite(reward) || !std::isfinite(alpha) ||
                  std::abs(alpha) > limit_deg * std::numbers::pi / 180.0;
  for (double v : raw.observation()) diverged = diverged || !std::isfinite(v);
  const double floor = -penalty;
  if (penalty > 0 && std::isfinite(reward)) reward = std::max(reward, floor);
  const bool truncated = !diverged && (raw.truncated() || steps >= max_steps);
  if (diverged) {
    const int remaining = std::max(0, max_steps - steps);
    reward = (std::isfinite(reward) ? reward : floor) + floor * remaining;
  }
  return {reward, diverged, truncated};
}

const std::vector<std::vector<double>> kGainSets = {
    {1.2, 0.01, 5, -0.25},    // stabilising (SPEC's constant gains)
    {1.09, 0.0096, 9.2, -0.23},  // stabilising (the fitted constant gains)
    {3, 0.05, 100, 2},        // wrong K_g sign: blows up within ~10 steps
    {1.2, 0.01, 5, 0.25},     // wrong K_g sign, mild: diverges after ~30 steps
    {3, 0, 100, -2},          // violent fin rates long before |alpha| reaches 60 deg
    {1.2, 0.05, 100, -0.1},
};

// Every (seed, substeps, gains) pair flown twice on one Session stream, with
// the server's defaults (SPEC) and with the trainer's options: the optioned
// episode's reward, terminated and truncated equal the trainer's rule applied
// to the default one, bit for bit, at every step.
void ExpectServerAppliesTheTrainersRule(double limit_deg, double penalty) {
  SCOPED_TRACE(::testing::Message() << "alpha limit " << limit_deg << " deg, penalty " << penalty);
  TestServer t;
  SessionClient session(t.stub());
  v1::ResetRequest reset;
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    for (uint32_t substeps : {1u, 5u}) {
      for (size_t g = 0; g < kGainSets.size(); ++g) {
        v1::EpisodeOptions raw = Options(seed);
        raw.set_substeps(substeps);
        raw.set_max_steps(200);
        *reset.add_episodes()->mutable_options() = raw;
        *reset.add_episodes()->mutable_options() =
            TrainerOptions(seed, substeps, limit_deg, penalty);
      }
    }
  }
  const v1::SessionResponse started = session.Reset(reset);
  ASSERT_TRUE(started.has_reset()) << started.error().message();
  const int pairs = reset.episodes_size() / 2;
  std::vector<uint64_t> raw_ids, trainer_ids;
  for (int p = 0; p < pairs; ++p) {
    const auto& raw = started.reset().episodes(2 * p);
    const auto& opt = started.reset().episodes(2 * p + 1);
    raw_ids.push_back(raw.episode_id());
    trainer_ids.push_back(opt.episode_id());
    // Same start; the options are echoed as sent.
    EXPECT_TRUE(BitEqual(raw.state().alpha(), opt.state().alpha()));
    EXPECT_EQ(opt.options().alpha_limit_deg(), limit_deg);
    EXPECT_EQ(opt.options().reward_floor(), -penalty);
    EXPECT_EQ(opt.options().diverged_step_reward(), -penalty);
    EXPECT_FALSE(raw.options().has_alpha_limit_deg());
    EXPECT_FALSE(raw.options().has_reward_floor());
  }

  int floored = 0, limit_ends = 0, non_finite_ends = 0, truncations = 0;
  std::vector<bool> live(pairs, true);
  for (int step = 1; step <= 200; ++step) {
    v1::StepRequest request;
    std::vector<int> in_batch;
    for (int p = 0; p < pairs; ++p) {
      if (!live[p]) continue;
      const auto& gains = kGainSets[p % kGainSets.size()];
      for (uint64_t id : {raw_ids[p], trainer_ids[p]}) {
        auto* item = request.add_steps();
        item->set_episode_id(id);
        for (double a : gains) item->add_action(a);
      }
      in_batch.push_back(p);
    }
    if (in_batch.empty()) break;
    const v1::SessionResponse answer = session.Step(request);
    ASSERT_TRUE(answer.has_step()) << answer.error().message();
    for (size_t k = 0; k < in_batch.size(); ++k) {
      const int p = in_batch[k];
      const v1::EpisodeResult& raw = answer.step().results(static_cast<int>(2 * k));
      const v1::EpisodeResult& got = answer.step().results(static_cast<int>(2 * k + 1));
      SCOPED_TRACE(::testing::Message() << "pair " << p << " step " << step);
      const TrainerStep want = TrainerRule(raw, step, 200, limit_deg, penalty);
      EXPECT_TRUE(BitEqual(got.reward(), want.reward))
          << got.reward() << " vs the trainer's " << want.reward;
      EXPECT_EQ(got.terminated(), want.diverged);
      EXPECT_EQ(got.truncated(), want.truncated);
      if (!want.diverged && std::isfinite(raw.reward()) && raw.reward() < -penalty) ++floored;
      if (want.diverged) ++(raw.terminated() ? non_finite_ends : limit_ends);
      if (want.truncated) ++truncations;
      if (want.diverged || want.truncated) live[p] = false;
    }
  }
  EXPECT_EQ(std::count(live.begin(), live.end(), true), 0);
  // Each branch of the rule was taken: the floor on flown steps, the alpha
  // limit, and the stabilising gains' truncation. (A state that stops being
  // finite while |alpha| is still under a limit of at most 180 deg does not
  // occur with these airframe dynamics; tests/sim covers that branch.)
  EXPECT_GT(floored, 0);
  EXPECT_GT(limit_ends, 0);
  EXPECT_GT(truncations, 0);
  std::printf("[ branches ] floored %d, alpha-limit ends %d, non-finite ends %d, truncations %d\n",
              floored, limit_ends, non_finite_ends, truncations);
}

TEST(EnvDivergence, ServerDecidesAsTheTrainersRuleDid) {
  ExpectServerAppliesTheTrainersRule(60.0, 10.0);  // trainer/configs/aeropilot.yaml
}

TEST(EnvDivergence, ServerDecidesAsTheTrainersRuleDidForOtherSettings) {
  ExpectServerAppliesTheTrainersRule(180.0, 10.0);  // the widest limit
  ExpectServerAppliesTheTrainersRule(25.0, 3.7);    // a penalty that is not a round number
}

// The same options over unary Reset/Step and over a Session stream give the
// same episode, and the server's terminated step ends it (FAILED_PRECONDITION
// on the next step, like any ended episode).
TEST(EnvDivergence, OptionsOverUnaryAndSessionAgree) {
  TestServer t;
  SessionClient session(t.stub());
  const v1::EpisodeOptions o = TrainerOptions(2, 5, 60.0, 10.0);
  v1::ResetResponse unary_reset;
  const auto unary = ResetOk(t.stub(), NewEpisodes(1, o), &unary_reset);
  const v1::SessionResponse stream_reset = session.Reset(NewEpisodes(1, o));
  ASSERT_TRUE(stream_reset.has_reset());
  const uint64_t stream_id = stream_reset.reset().episodes(0).episode_id();
  ExpectSameResult(unary_reset.episodes(0), stream_reset.reset().episodes(0));
  EXPECT_EQ(unary_reset.episodes(0).options().SerializeAsString(),
            stream_reset.reset().episodes(0).options().SerializeAsString());
  const std::vector<double> bad = {1.2, 0.01, 5, 0.25};
  int steps = 0;
  for (bool done = false; !done; ++steps) {
    const v1::StepResponse a = StepOk(t.stub(), StepAll(unary, bad));
    const v1::SessionResponse b = session.Step(StepAll({stream_id}, bad));
    ASSERT_TRUE(b.has_step()) << b.error().message();
    ExpectSameResult(a.results(0), b.step().results(0));
    done = a.results(0).terminated() || a.results(0).truncated();
    ASSERT_LT(steps, 200);
  }
  EXPECT_LT(steps, 200);  // ended by the alpha limit, not truncated
  const grpc::Status after = StepStatus(t.stub(), StepAll(unary, bad));
  EXPECT_EQ(after.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(after.error_message().find("is terminated"), std::string::npos) << after.error_message();
}

// GetSpec (unary and in-band) publishes the options with their bounds and
// SPEC's defaults: +-inf for "none", -10 per remaining step.
TEST(EnvDivergence, GetSpecPublishesTheOptions) {
  TestServer t;
  grpc::ClientContext ctx;
  v1::GetSpecResponse unary;
  ASSERT_TRUE(t.stub().GetSpec(&ctx, v1::GetSpecRequest{}, &unary).ok());
  SessionClient session(t.stub());
  v1::SessionRequest ask;
  ask.mutable_spec();
  const v1::SessionResponse in_band = session.Call(ask);
  ASSERT_TRUE(in_band.has_spec());
  for (const v1::GetSpecResponse* spec : {static_cast<const v1::GetSpecResponse*>(&unary), &in_band.spec()}) {
    const auto find = [&](const std::string& name) {
      for (const auto& o : spec->options()) {
        if (o.name() == name) return o;
      }
      ADD_FAILURE() << name << " is not in GetSpec";
      return v1::OptionSpec{};
    };
    const auto limit = find("alpha_limit_deg");
    EXPECT_EQ(limit.unit(), "deg");
    EXPECT_EQ(limit.default_value(), kInf);
    EXPECT_EQ(limit.min(), 1.0);
    EXPECT_EQ(limit.max(), 180.0);
    const auto floor = find("reward_floor");
    EXPECT_EQ(floor.default_value(), -kInf);
    EXPECT_EQ(floor.min(), -1e6);
    EXPECT_EQ(floor.max(), 0.0);
    const auto charge = find("diverged_step_reward");
    EXPECT_EQ(charge.default_value(), -10.0);
    EXPECT_EQ(charge.min(), -1e6);
    EXPECT_EQ(charge.max(), 0.0);
    EXPECT_FALSE(limit.description().empty());
  }
}

}  // namespace
}  // namespace aeropilot::env::testing
