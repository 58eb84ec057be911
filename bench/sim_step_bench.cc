// In-process cost of the physics core: one control step of one episode
// (RK4, N substeps), the pieces inside it, and a reset.
#include <benchmark/benchmark.h>

#include <vector>

#include "server/sim/atmosphere.h"
#include "server/sim/episode.h"
#include "server/sim/options.h"

namespace aeropilot::sim {
namespace {

const double kGains[4] = {1.2, 0.01, 5, -0.25};

EpisodeConfig Config(uint64_t seed, int substeps) {
  EpisodeRequest r;
  r.seed = seed;
  r.substeps = substeps;
  return ResolveEpisodeConfig(r, 0);
}

// One control step; the episode restarts (outside the timing) when done.
void BM_EpisodeStep(benchmark::State& state) {
  const int substeps = static_cast<int>(state.range(0));
  Episode ep;
  uint64_t seed = 0;
  ep.Reset(Config(seed, substeps));
  for (auto _ : state) {
    benchmark::DoNotOptimize(ep.Step(kGains));
    if (ep.done()) {
      state.PauseTiming();
      ep.Reset(Config(++seed, substeps));
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EpisodeStep)->Arg(1)->Arg(5)->Arg(10);

// Stepping a contiguous batch, as the env server does per worker thread.
void BM_BatchStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::vector<Episode> eps(n);
  for (int i = 0; i < n; ++i) eps[i].Reset(Config(i, kDefaultSubsteps));
  for (auto _ : state) {
    for (Episode& ep : eps) {
      if (ep.done()) ep.Reset(Config(ep.config().seed + n, kDefaultSubsteps));
      benchmark::DoNotOptimize(ep.Step(kGains));
    }
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_BatchStep)->Arg(256)->Arg(4096);

void BM_Reset(benchmark::State& state) {
  Episode ep;
  uint64_t seed = 0;
  for (auto _ : state) {
    EpisodeRequest r;
    r.seed = ++seed;
    ep.Reset(ResolveEpisodeConfig(r, 0));
    benchmark::DoNotOptimize(ep.state());
  }
}
BENCHMARK(BM_Reset);

void BM_Atmosphere(benchmark::State& state) {
  double h = 6000;
  for (auto _ : state) {
    benchmark::DoNotOptimize(Isa1976(h));
    h = h > 14000 ? 6000 : h + 1.0;
  }
}
BENCHMARK(BM_Atmosphere);

}  // namespace
}  // namespace aeropilot::sim

BENCHMARK_MAIN();
