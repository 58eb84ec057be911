// Prioritised replay: sampling frequencies, importance-sampling weights, new
// transitions at the largest priority, priorities from an agent's update, the
// beta schedule and the checkpoint round trip.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "trainer/ddpg/agent.h"
#include "trainer/ddpg/replay_buffer.h"

namespace aeropilot::ddpg {
namespace {

// Transition i: obs (i, -i), reward -i, so a sample names its slot.
void AddNumbered(ReplayBuffer* b, int i) {
  const float obs[2] = {float(i), float(-i)}, critic[3] = {float(i), 0, 1}, action[1] = {float(i) / 10};
  const float next[2] = {float(i + 1), 0}, next_critic[3] = {float(i + 1), 0, 1};
  b->Add(obs, critic, action, -float(i), 0.99f, next, next_critic, false);
}

PriorityOptions Options(double alpha) {
  PriorityOptions o;
  o.enabled = true;
  o.alpha = alpha;
  o.epsilon = 0.01;
  return o;
}

// Buffer of 8 transitions whose TD errors are 0.1, 0.2, .., 0.8 (slot = transition).
ReplayBuffer EightWithErrors(double alpha, std::vector<double>* p_alpha) {
  ReplayBuffer b(8, 2, 3, 1);
  b.EnablePriorities(Options(alpha));
  for (int i = 0; i < 8; ++i) AddNumbered(&b, i);
  Batch all;
  nn::MatrixF td(1, 8);
  for (int i = 0; i < 8; ++i) {
    all.slot.push_back(i);
    td(0, i) = (i % 2 ? -1.0f : 1.0f) * 0.1f * static_cast<float>(i + 1);  // the sign must not matter
  }
  b.UpdatePriorities(all, td);
  p_alpha->clear();
  for (int i = 0; i < 8; ++i)
    p_alpha->push_back(std::pow(std::abs(static_cast<double>(td(0, i))) + 0.01, alpha));
  return b;
}

TEST(ReplayPriorities, SamplingFrequenciesMatchThePriorities) {
  std::vector<double> p;
  const ReplayBuffer b = EightWithErrors(0.6, &p);
  double sum = 0;
  for (double v : p) sum += v;
  std::mt19937_64 rng(11);
  Batch batch;
  std::vector<double> seen(8, 0.0);
  const int batches = 1000, n = 64;
  for (int k = 0; k < batches; ++k) {
    b.SamplePrioritised(n, 0.5, rng, &batch);
    for (int j = 0; j < n; ++j) {
      const int slot = static_cast<int>(batch.slot[j]);
      ASSERT_EQ(batch.obs(0, j), float(slot));  // the batch holds the drawn slot's transition
      ASSERT_EQ(batch.reward(0, j), -float(slot));
      seen[slot] += 1;
    }
  }
  // Pearson's chi-square over 8 cells (7 degrees of freedom): 24.3 is its
  // 0.999 quantile for independent draws; stratified draws vary less, so a
  // right tree passes with room. Expected values under wrong samplers: uniform
  // ~9900, a tree off by one leaf ~20000, alpha ignored (p^1) ~2200.
  double chi2 = 0;
  for (int i = 0; i < 8; ++i) {
    const double expected = batches * n * p[i] / sum;
    chi2 += (seen[i] - expected) * (seen[i] - expected) / expected;
  }
  EXPECT_LT(chi2, 24.3);
}

TEST(ReplayPriorities, ImportanceWeightsFollowTheFormula) {
  std::vector<double> p;
  const ReplayBuffer b = EightWithErrors(0.7, &p);
  double sum = 0;
  for (double v : p) sum += v;
  std::mt19937_64 rng(5);
  Batch batch;
  const double beta = 0.55;
  b.SamplePrioritised(32, beta, rng, &batch);
  ASSERT_EQ(batch.weight.cols(), 32);
  std::vector<double> w;
  double max_w = 0;
  for (int j = 0; j < 32; ++j) {
    const double prob = p[batch.slot[j]] / sum;
    EXPECT_NEAR(b.priorities().probability(batch.slot[j]), prob, 1e-12);
    w.push_back(std::pow(8 * prob, -beta));
    max_w = std::max(max_w, w.back());
  }
  for (int j = 0; j < 32; ++j) EXPECT_NEAR(batch.weight(0, j), w[j] / max_w, 1e-6) << j;
  EXPECT_EQ(batch.weight.maxCoeff(), 1.0f);
  EXPECT_LT(batch.weight.minCoeff(), 0.9f);  // the weights are not all one
}

TEST(ReplayPriorities, NewTransitionsGetTheLargestPriority) {
  ReplayBuffer b(4, 2, 3, 1);
  b.EnablePriorities(Options(0.6));
  AddNumbered(&b, 0);
  EXPECT_EQ(b.priorities().priority(0), 1.0);  // nothing seen yet: 1
  AddNumbered(&b, 1);
  Batch drawn;
  drawn.slot = {0, 1};
  nn::MatrixF td(1, 2);
  td << 3.0f, -0.5f;
  b.UpdatePriorities(drawn, td);
  EXPECT_DOUBLE_EQ(b.priorities().priority(0), 3.01);
  EXPECT_DOUBLE_EQ(b.priorities().priority(1), 0.51);
  EXPECT_DOUBLE_EQ(b.priorities().max_priority(), 3.01);
  AddNumbered(&b, 2);
  EXPECT_DOUBLE_EQ(b.priorities().priority(2), 3.01);
  // A later smaller error does not lower the largest.
  td << 0.1f, 0.1f;
  b.UpdatePriorities(drawn, td);
  AddNumbered(&b, 3);
  EXPECT_DOUBLE_EQ(b.priorities().priority(3), 3.01);
}

TEST(ReplayPriorities, AnAgentUpdateSetsThePrioritiesFromItsTdErrors) {
  for (bool twin : {false, true}) {
    AgentOptions o;
    o.obs_size = o.critic_obs_size = 2;
    o.action_size = 1;
    o.actor_hidden = o.critic_hidden = {8};
    o.twin_critics = twin;
    Agent agent(o, 3);
    ReplayBuffer b(16, 2, 2, 1);
    b.EnablePriorities(Options(0.6));
    for (int i = 0; i < 16; ++i) {
      const float obs[2] = {0.1f * i, -0.05f * i}, action[1] = {0.02f * i - 0.1f};
      b.Add(obs, obs, action, -0.3f * i, 0.99f, obs, obs, i % 5 == 0);
    }
    std::mt19937_64 rng(2);
    Batch batch;
    b.SamplePrioritised(8, 0.4, rng, &batch);
    // The TD errors the update must report: first critic, before its step.
    nn::Mlp::Workspace ws;
    nn::MatrixF next_in(3, 8), in(3, 8);
    next_in.topRows(2) = batch.next_critic_obs;
    next_in.bottomRows(1) = Agent(o, 3).Act(batch.next_obs);  // target actor = actor at the start
    nn::MatrixF q_next = agent.critic(0).Forward(next_in, &ws);  // target critic = critic at the start
    if (twin) {
      nn::Mlp::Workspace ws2;
      q_next = q_next.cwiseMin(agent.critic(1).Forward(next_in, &ws2));
    }
    in.topRows(2) = batch.critic_obs;
    in.bottomRows(1) = batch.action;
    const nn::MatrixF y = batch.reward.array() + batch.discount.array() * (1.0f - batch.done.array()) * q_next.array();
    const nn::MatrixF expected_td = agent.critic(0).Forward(in, &ws) - y;
    agent.Update(batch);
    ASSERT_EQ(agent.td_error().cols(), 8);
    for (int j = 0; j < 8; ++j) EXPECT_NEAR(agent.td_error()(0, j), expected_td(0, j), 1e-5) << j;
    b.UpdatePriorities(batch, agent.td_error());
    for (int j = 0; j < 8; ++j) {
      const double p = b.priorities().priority(batch.slot[j]);
      EXPECT_NE(p, 1.0) << j;  // changed from the initial largest priority
      EXPECT_NEAR(p, std::abs(agent.td_error()(0, j)) + 0.01, 1e-12) << j;
    }
  }
}

TEST(ReplayPriorities, BetaGrowsLinearlyToOne) {
  EXPECT_DOUBLE_EQ(AnnealedBeta(0.4, 0, 1000), 0.4);
  EXPECT_DOUBLE_EQ(AnnealedBeta(0.4, 500, 1000), 0.7);
  EXPECT_DOUBLE_EQ(AnnealedBeta(0.4, 1000, 1000), 1.0);
  EXPECT_DOUBLE_EQ(AnnealedBeta(0.4, 5000, 1000), 1.0);
  EXPECT_DOUBLE_EQ(AnnealedBeta(0.4, 3, 0), 1.0);
}

TEST(ReplayPriorities, CheckpointKeepsThePrioritiesInInsertionOrder) {
  ReplayBuffer b(4, 2, 3, 1);
  b.EnablePriorities(Options(0.6));
  for (int i = 0; i < 6; ++i) AddNumbered(&b, i);  // slots hold 4, 5, 2, 3
  Batch drawn;
  drawn.slot = {0, 1, 2, 3};
  nn::MatrixF td(1, 4);
  td << 0.4f, 0.5f, 0.2f, 0.3f;  // transitions 4, 5, 2, 3
  b.UpdatePriorities(drawn, td);
  nn::TensorArchive archive;
  b.AddTo(&archive);
  const std::vector<double> saved = archive.F64("replay/priority", {4}).value();
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(saved[k], 0.2 + 0.1 * k + 0.01, 1e-6) << k;  // 2, 3, 4, 5
  nn::TensorArchive parsed = nn::TensorArchive::Parse(archive.Serialize()).value();
  ReplayBuffer c(4, 2, 3, 1);
  c.EnablePriorities(Options(0.6));
  ASSERT_TRUE(c.ReadFrom(parsed).ok());
  EXPECT_EQ(c.priorities().max_priority(), b.priorities().max_priority());
  // Restored oldest first: slot k holds transition 2 + k with its own priority.
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(c.priorities().priority(k), 0.2 + 0.1 * k + 0.01, 1e-6) << k;
}

TEST(ReplayPriorities, ResumedBufferDrawsTheSameTransitions) {
  // A buffer that has not wrapped (the trainer's never does: its capacity is
  // at least the run's transitions) keeps its slots through a checkpoint.
  std::vector<double> p;
  const ReplayBuffer b = EightWithErrors(0.6, &p);
  nn::TensorArchive archive;
  b.AddTo(&archive);
  nn::TensorArchive parsed = nn::TensorArchive::Parse(archive.Serialize()).value();
  ReplayBuffer c(8, 2, 3, 1);
  c.EnablePriorities(Options(0.6));
  ASSERT_TRUE(c.ReadFrom(parsed).ok());
  std::mt19937_64 r1(9), r2(9);
  Batch x, y;
  b.SamplePrioritised(16, 0.6, r1, &x);
  c.SamplePrioritised(16, 0.6, r2, &y);
  EXPECT_EQ(x.obs, y.obs);
  EXPECT_EQ(x.weight, y.weight);
}

TEST(ReplayPriorities, AStateWithoutPrioritiesIsRefused) {
  ReplayBuffer uniform(4, 2, 3, 1);
  for (int i = 0; i < 3; ++i) AddNumbered(&uniform, i);
  nn::TensorArchive archive;
  uniform.AddTo(&archive);
  ReplayBuffer c(4, 2, 3, 1);
  c.EnablePriorities(Options(0.6));
  const absl::Status s = c.ReadFrom(archive);
  EXPECT_NE(s.message().find("replay/priority: missing"), absl::string_view::npos) << s;
}

}  // namespace
}  // namespace aeropilot::ddpg
