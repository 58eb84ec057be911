// The agent learns where the answer is known: a one-step bandit whose best
// action depends on the observation.
#include <algorithm>

#include <gtest/gtest.h>

#include "trainer/ddpg/agent.h"

namespace aeropilot::ddpg {
namespace {

// Reward -(u - 0.5 s)^2 for observation s in [-1, 1], episodes of one step.
void TrainBandit(const AgentOptions& o, double* error_before, double* error_after) {
  Agent agent(o, 3);
  ReplayBuffer replay(20000, 1, 1, 1);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<float> obs(-1, 1), act(-1, 1);
  auto error = [&] {
    nn::MatrixF s(1, 21);
    for (int j = 0; j < 21; ++j) s(0, j) = -1.0f + 0.1f * j;
    const nn::MatrixF u = agent.Act(s);
    return static_cast<double>((u - 0.5f * s).cwiseAbs().maxCoeff());
  };
  *error_before = error();
  Batch batch;
  for (int i = 0; i < 6000; ++i) {
    const float s = obs(rng), a = act(rng), r = -(a - 0.5f * s) * (a - 0.5f * s);
    replay.Add(&s, &s, &a, r, 0.0f, &s, &s, true);
    if (replay.size() >= 64) {
      replay.Sample(64, rng, &batch);
      agent.Update(batch);
    }
  }
  *error_after = error();
}

TEST(Agent, DdpgLearnsAStateDependentOptimum) {
  AgentOptions o;
  o.obs_size = o.critic_obs_size = o.action_size = 1;
  o.actor_hidden = o.critic_hidden = {32, 32};
  o.tau = 0.01;
  double before, after;
  TrainBandit(o, &before, &after);
  EXPECT_GT(before, 0.2);
  EXPECT_LT(after, 0.1);
}

TEST(Agent, Td3OptionsLearnItToo) {
  AgentOptions o;
  o.obs_size = o.critic_obs_size = o.action_size = 1;
  o.actor_hidden = o.critic_hidden = {32, 32};
  o.tau = 0.01;
  o.twin_critics = true;
  o.target_noise = 0.1;
  o.actor_delay = 2;
  double before, after;
  TrainBandit(o, &before, &after);
  EXPECT_LT(after, 0.1);
}

TEST(Agent, WarmStartSetsTheInitialAction) {
  AgentOptions o;
  o.obs_size = 3;
  o.critic_obs_size = 11;
  o.action_size = 4;
  o.actor_output_init_scale = 0.0;
  o.initial_u = {0.2, -0.4, 0.6, -0.8};
  Agent agent(o, 1);
  const nn::MatrixF u = agent.Act(nn::MatrixF::Random(3, 5));
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(u(i, j), o.initial_u[i], 1e-6);
}

// Pre-training on a table: the actor (and its target, which Update's
// bootstrap uses) reproduces a state-dependent map it was fitted to; the
// warm-started near-constant actor does not before the fit.
TEST(Agent, FitActorReproducesATable) {
  AgentOptions o;
  o.obs_size = 3;
  o.critic_obs_size = 3;
  o.action_size = 2;
  o.actor_output_init_scale = 0.01;
  o.initial_u = {0.1, -0.1};
  Agent agent(o, 5);
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<float> d(-1, 1);
  nn::MatrixF obs(3, 300), u(2, 300);
  for (int j = 0; j < 300; ++j) {
    for (int i = 0; i < 3; ++i) obs(i, j) = d(rng);
    u(0, j) = 0.6f * obs(1, j) - 0.2f * obs(2, j);
    u(1, j) = -0.5f + 0.3f * obs(0, j) * obs(1, j);
  }
  const double before = (agent.Act(obs) - u).cwiseAbs().maxCoeff();
  const double rms = agent.FitActor(obs, u, 3000, 3e-3);
  const double after = (agent.Act(obs) - u).cwiseAbs().maxCoeff();
  EXPECT_GT(before, 0.5);
  EXPECT_LT(rms, 0.02);
  EXPECT_LT(after, 0.1);
  // The target actor follows: a critic-only update's target uses it, and the
  // archive holds it beside the actor.
  nn::TensorArchive archive;
  agent.AddTo(&archive);
  nn::Parameters target = nn::Parameters::ZerosLike(agent.actor().params());
  ASSERT_TRUE(archive.ReadParameters("target_actor/", &target).ok());
  for (size_t l = 0; l < target.weights.size(); ++l)
    EXPECT_TRUE(target.weights[l].isApprox(agent.actor().params().weights[l]));
}

TEST(Agent, CriticWarmupLeavesTheActorAlone) {
  AgentOptions o;
  o.obs_size = o.critic_obs_size = o.action_size = 1;
  Agent agent(o, 2);
  const nn::MatrixF w0 = agent.actor().params().weights[0];
  ReplayBuffer replay(100, 1, 1, 1);
  for (int i = 0; i < 100; ++i) {
    const float s = 0.01f * i, a = -s, r = s;
    replay.Add(&s, &s, &a, r, 0.9f, &s, &s, false);
  }
  std::mt19937_64 rng(1);
  Batch batch;
  for (int i = 0; i < 10; ++i) {
    replay.Sample(16, rng, &batch);
    EXPECT_FALSE(agent.Update(batch, /*train_actor=*/false).actor_updated);
  }
  EXPECT_TRUE(agent.actor().params().weights[0].isApprox(w0));
  replay.Sample(16, rng, &batch);
  EXPECT_TRUE(agent.Update(batch, true).actor_updated);
  EXPECT_FALSE(agent.actor().params().weights[0].isApprox(w0));
}

// Sum over every weight and bias of |after - before|.
double Moved(const nn::Parameters& before, const nn::Parameters& after) {
  double sum = 0.0;
  for (size_t l = 0; l < before.weights.size(); ++l) {
    sum += static_cast<double>((after.weights[l] - before.weights[l]).cwiseAbs().sum());
    sum += static_cast<double>((after.biases[l] - before.biases[l]).cwiseAbs().sum());
  }
  return sum;
}

// One batch of random transitions of the default sizes.
Batch RandomBatch() {
  ReplayBuffer replay(64, 3, 3, 4);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<float> d(-1, 1);
  for (int i = 0; i < 64; ++i) {
    const float s[3] = {d(rng), d(rng), d(rng)}, s2[3] = {d(rng), d(rng), d(rng)};
    const float u[4] = {d(rng), d(rng), d(rng), d(rng)};
    replay.Add(s, s, u, d(rng), 0.9f, s2, s2, false);
  }
  Batch batch;
  replay.Sample(64, rng, &batch);
  return batch;
}

// The schedule reaches the optimisers: two agents alike but for a linear
// schedule (to 0.1 over 2 updates) make the same first update (fraction 1,
// Adam's first step moving every weight by about the rate) and, from the same
// state and batch, second updates whose parameter deltas differ by the
// scheduled fraction 1 - 0.9 / 2 = 0.55 (Adam's delta is the rate times a
// direction that both agents share).
TEST(Agent, UpdatesUseTheScheduledLearningRates) {
  const Batch batch = RandomBatch();
  for (const bool critic : {true, false}) {
    SCOPED_TRACE(critic ? "critic" : "actor");
    AgentOptions o;
    o.actor_adam.learning_rate = 1e-3;
    // For the actor's deltas the critic must not learn, or the actor's
    // second gradient would differ between the agents.
    o.critic_adam.learning_rate = critic ? 2e-3 : 0.0;
    const double lr = critic ? o.critic_adam.learning_rate : o.actor_adam.learning_rate;
    AgentOptions scheduled = o;
    scheduled.learning_rate_schedule = {LearningRateScheduleKind::kLinear, 0.1, 2};
    Agent constant_agent(o, 11), scheduled_agent(scheduled, 11);
    auto params = [&](const Agent& a) { return critic ? a.critic(0).params() : a.actor().params(); };
    const nn::Parameters start = params(scheduled_agent);
    constant_agent.Update(batch);
    scheduled_agent.Update(batch);
    const nn::Parameters first = params(scheduled_agent);
    EXPECT_EQ(Moved(params(constant_agent), first), 0.0);  // the same first step
    double largest = 0.0;
    for (size_t l = 0; l < start.weights.size(); ++l)
      largest = std::max<double>(largest, (first.weights[l] - start.weights[l]).cwiseAbs().maxCoeff());
    EXPECT_NEAR(largest, lr, 1e-3 * lr);
    constant_agent.Update(batch);
    scheduled_agent.Update(batch);
    const double ratio = Moved(first, params(scheduled_agent)) / Moved(first, params(constant_agent));
    EXPECT_NEAR(ratio, 0.55, 1e-3);
  }
}

TEST(Agent, ArchiveRoundTripRestoresEverything) {
  AgentOptions o;
  o.twin_critics = true;
  Agent a(o, 5), b(o, 6);
  ReplayBuffer replay(100, 3, 3, 4);
  std::mt19937_64 rng(1);
  for (int i = 0; i < 100; ++i) {
    const float s[3] = {0.1f * i, 0, 1}, u[4] = {0, 0.1f, 0.2f, 0.3f};
    replay.Add(s, s, u, -1.0f, 0.9f, s, s, false);
  }
  Batch batch;
  for (int i = 0; i < 5; ++i) {
    replay.Sample(64, rng, &batch);
    a.Update(batch);
  }
  nn::TensorArchive archive;
  a.AddTo(&archive);
  ASSERT_TRUE(b.ReadFrom(nn::TensorArchive::Parse(archive.Serialize()).value()).ok());
  EXPECT_EQ(b.updates(), 5);
  // Same state: the next update produces the same networks.
  replay.Sample(64, rng, &batch);
  a.Update(batch);
  b.Update(batch);
  EXPECT_TRUE(a.actor().params().weights[1].isApprox(b.actor().params().weights[1]));
  EXPECT_TRUE(a.critic(1).params().weights[0].isApprox(b.critic(1).params().weights[0]));
}

}  // namespace
}  // namespace aeropilot::ddpg
