// Per-episode optimal constant gains for one start: the search behind the
// per-episode bound of docs/baselines.md, and (stable_only) its variant whose
// optimum is the best constant gains that the evaluator calls stable there.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "server/sim/episode.h"

namespace aeropilot::tools {

// The search space: (log K_DC, log K_A, log K_I, log -K_g), SPEC's only
// stabilising sign pattern K_DC, K_A, K_I > 0 > K_g.
std::array<double, 4> GainsFromSearch(const std::vector<double>& u);
std::vector<double> SearchFromGains(const std::array<double, 4>& g);

// The episode's return with constant gains g (Episode::Step until done).
double ConstantGainReturn(const sim::EpisodeConfig& start, const std::array<double, 4>& g);

struct PerEpisodeSearchOptions {
  int simplex_evaluations = 300;    // the simplex from x0 (the local search)
  bool global = true;               // also differential evolution + a polishing simplex
  int de_evaluations = 600;
  int polish_evaluations = 100;
  uint64_t de_seed = 1;
  // Reject candidates the evaluator's episode verdict (eval::RunEpisode at
  // decision interval 1: not diverged, fin below 90 deg, no growing fin-rate
  // oscillation) calls unstable: they rank after every stable candidate, among
  // themselves by their peak |fin| (the nearer the fin limit, the better), so a
  // search that starts among unstable gains still moves toward stable ones.
  bool stable_only = false;
};

struct PerEpisodeOptimum {
  std::array<double, 4> gains{};
  double episode_return = 0;  // of `gains` at this start
  // By the evaluator's verdict; under stable_only false means no stable
  // candidate was found (gains is then the least unstable one met).
  bool stable = false;
  double peak_abs_delta_rad = 0;
  double simplex_return = 0;  // the local search's best (what the bound used alone before)
  double global_return = 0;   // the evolution + polish best (global only)
};

// Per start: the simplex from x0 (search space), and (global) seeded
// differential evolution over the action space's box (each magnitude from 1e-3
// of its bound up to it), its population seeded with x0 and `also_seed`,
// polished by a simplex; the better of the two. The same inputs give the same
// result.
PerEpisodeOptimum SearchEpisodeGains(const sim::EpisodeConfig& start, const std::vector<double>& x0,
                                     const std::vector<double>& also_seed,
                                     const PerEpisodeSearchOptions& options);

}  // namespace aeropilot::tools
