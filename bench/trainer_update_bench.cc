// Cost of the trainer's inner loop on one thread: one DDPG / TD3 update
// (batch 64; the paper's 3-64-64-4 actor and 7-64-64-1 critic, or the
// default recipe's 15-64-64-1 full-state critic), the actor
// pass that picks a batch of actions, and a replay mini-batch draw.
#include <random>

#include <benchmark/benchmark.h>

#include "trainer/ddpg/agent.h"
#include "trainer/ddpg/replay_buffer.h"

namespace aeropilot::ddpg {
namespace {

ReplayBuffer FilledReplay(int obs, int critic_obs, int n) {
  ReplayBuffer replay(n, obs, critic_obs, 4);
  std::mt19937_64 rng(1);
  std::normal_distribution<float> g;
  std::vector<float> o(obs), c(critic_obs), a(4), o2(obs), c2(critic_obs);
  for (int i = 0; i < n; ++i) {
    for (auto* v : {&o, &o2}) for (auto& x : *v) x = g(rng);
    for (auto* v : {&c, &c2}) for (auto& x : *v) x = g(rng);
    for (auto& x : a) x = std::tanh(g(rng));
    replay.Add(o.data(), c.data(), a.data(), -std::abs(g(rng)), 0.99f, o2.data(), c2.data(), i % 200 == 199);
  }
  return replay;
}

void Run(benchmark::State& state, const AgentOptions& o) {
  Agent agent(o, 1);
  ReplayBuffer replay = FilledReplay(o.obs_size, o.critic_obs_size, 50000);
  std::mt19937_64 rng(2);
  Batch batch;
  replay.Sample(64, rng, &batch);
  for (auto _ : state) {
    UpdateStats s = agent.Update(batch);
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["updates_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()),
                                                       benchmark::Counter::kIsRate);
}

void BM_DdpgUpdatePaper(benchmark::State& state) {
  AgentOptions o;  // paper: DDPG, critic on (alpha, M, h) + 4 actions
  o.actor_adam.l2 = o.critic_adam.l2 = 6e-3;
  o.actor_adam.grad_clip_norm = o.critic_adam.grad_clip_norm = 1.0;
  Run(state, o);
}
BENCHMARK(BM_DdpgUpdatePaper);

void BM_DdpgUpdateDefaultRecipe(benchmark::State& state) {
  AgentOptions o;  // default recipe: DDPG with a full-state critic (11 + 4 inputs)
  o.critic_obs_size = 11;
  o.actor_adam.grad_clip_norm = o.critic_adam.grad_clip_norm = 1.0;
  o.actor_adam.l2 = o.critic_adam.l2 = 1e-4;
  Run(state, o);
}
BENCHMARK(BM_DdpgUpdateDefaultRecipe);

void BM_Td3UpdateFullState(benchmark::State& state) {
  AgentOptions o;  // the "+ TD3" ablation: twin full-state critics, delayed actor
  o.critic_obs_size = 11;
  o.twin_critics = true;
  o.target_noise = 0.05;
  o.actor_delay = 2;
  o.actor_adam.grad_clip_norm = o.critic_adam.grad_clip_norm = 1.0;
  o.actor_adam.l2 = o.critic_adam.l2 = 1e-4;
  Run(state, o);
}
BENCHMARK(BM_Td3UpdateFullState);

void BM_ActorActions(benchmark::State& state) {
  AgentOptions o;
  Agent agent(o, 1);
  nn::MatrixF obs = nn::MatrixF::Random(3, state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(agent.Act(obs).data());
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_ActorActions)->Arg(16)->Arg(200);

void BM_ReplaySample64(benchmark::State& state) {
  ReplayBuffer replay = FilledReplay(3, 11, 200000);
  std::mt19937_64 rng(3);
  Batch batch;
  for (auto _ : state) {
    replay.Sample(64, rng, &batch);
    benchmark::DoNotOptimize(batch.reward.data());
  }
}
BENCHMARK(BM_ReplaySample64);

}  // namespace
}  // namespace aeropilot::ddpg

BENCHMARK_MAIN();
