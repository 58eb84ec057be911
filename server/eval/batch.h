// Many evaluation episodes at once: scenario resolution with per-index seeds,
// the Monte Carlo aerodynamic draws, a work-splitting loop over a few
// threads that stops on request, and the summary statistics.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "server/eval/episode_runner.h"
#include "server/sim/aero.h"
#include "server/sim/episode_config.h"

namespace aeropilot::eval {

// The seed of item i of a request with seed `seed` (SplitMix64 of both), so
// results never depend on the thread count or the order of completion.
uint64_t SeedFor(uint64_t seed, uint64_t i);

// Nine factors, each uniform in [1 - u, 1 + u], drawn from `seed`.
sim::AeroScale DrawAeroScale(uint64_t seed, double uncertainty);

// Runs fn(i) for i in [0, n) on `threads` threads (the caller's included).
// Stops handing out work once *stop is true; returns how many ran.
size_t ParallelFor(size_t n, int threads, const std::atomic<bool>* stop,
                   const std::function<void(size_t)>& fn);

// Runs every config, each decision of the policy held `decision_interval`
// steps (RunEpisode); `done` (if given) counts finished episodes.
// Returns false if stopped before the end.
bool RunEpisodes(const GainPolicy& policy, const std::vector<sim::EpisodeConfig>& configs,
                 int decision_interval, bool keep_trajectories, int threads,
                 const std::atomic<bool>* stop, std::atomic<uint32_t>* done,
                 std::vector<EpisodeRun>* runs);

struct MetricStats {
  std::string metric;
  double median = 0, p10 = 0, p90 = 0, worst = 0, mean = 0;
};

struct BatchSummary {
  size_t episodes = 0;
  size_t diverged = 0;         // terminated by the sim
  double fraction_stable = 0;  // over all episodes
  double median_return = 0;    // over all episodes, divergence charges included
  std::vector<MetricStats> metrics;  // in EpisodeMetrics field order, diverged ones left out
};

// Percentiles by linear interpolation between order statistics, over the
// episodes that did not diverge (NaN if none); `worst` is the lowest return
// and the largest of every other metric; `mean` over the finite values.
// median_return alone is over every episode.
BatchSummary Summarise(const std::vector<EpisodeRun>& runs);

}  // namespace aeropilot::eval
