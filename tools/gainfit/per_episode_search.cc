#include "tools/gainfit/per_episode_search.h"

#include <algorithm>
#include <cmath>

#include "server/eval/episode_runner.h"
#include "server/eval/gain_policy.h"
#include "server/sim/action_space.h"
#include "tools/gainfit/differential_evolution.h"
#include "tools/gainfit/nelder_mead.h"

namespace aeropilot::tools {
namespace {

// An unstable candidate's cost: above any stable one's (minus a return; the
// worst stable optimum of the bound's starts is about -80) plus its peak fin.
constexpr double kUnstableCost = 1e6;

eval::EpisodeRun Judge(const sim::EpisodeConfig& start, const std::array<double, 4>& g) {
  const eval::ConstantGainPolicy policy(sim::Gains::FromArray(g.data()));
  return eval::RunEpisode(policy, start, 1, /*keep_trajectory=*/false);
}

}  // namespace

std::array<double, 4> GainsFromSearch(const std::vector<double>& u) {
  return {std::exp(u[0]), std::exp(u[1]), std::exp(u[2]), -std::exp(u[3])};
}

std::vector<double> SearchFromGains(const std::array<double, 4>& g) {
  return {std::log(g[0]), std::log(g[1]), std::log(g[2]), std::log(-g[3])};
}

double ConstantGainReturn(const sim::EpisodeConfig& start, const std::array<double, 4>& g) {
  sim::Episode ep;
  ep.Reset(start);
  double ret = 0;
  while (!ep.done()) ret += ep.Step(g).reward;
  return ret;
}

PerEpisodeOptimum SearchEpisodeGains(const sim::EpisodeConfig& start, const std::vector<double>& x0,
                                     const std::vector<double>& also_seed,
                                     const PerEpisodeSearchOptions& o) {
  auto f = [&](const std::vector<double>& u) {
    const auto g = GainsFromSearch(u);
    if (!o.stable_only) return -ConstantGainReturn(start, g);
    const eval::EpisodeRun run = Judge(start, g);
    if (run.metrics.stable) return -run.metrics.episode_return;
    return kUnstableCost + std::min(run.metrics.peak_abs_delta_rad, kUnstableCost);
  };
  // Under stable_only a stable candidate's cost is minus its return, so
  // -cost is the return only for those; the verdict below says which it is.
  auto best = NelderMead(f, x0, {0.3, 0.3, 0.3, 0.3}, o.simplex_evaluations, 1e-6);
  PerEpisodeOptimum out;
  out.simplex_return = out.global_return = -best.f;
  if (o.global) {
    std::vector<double> lower, upper;
    for (const auto& d : sim::ActionSpace(sim::ActionMode::kGains)) {
      upper.push_back(std::log(d.high));
      lower.push_back(std::log(1e-3 * d.high));
    }
    DifferentialEvolutionOptions de;
    de.max_evaluations = o.de_evaluations;
    de.seed = o.de_seed;
    const auto d = DifferentialEvolution(f, lower, upper, {x0, also_seed}, de);
    const auto p = NelderMead(f, d.x, {0.1, 0.1, 0.1, 0.1}, o.polish_evaluations, 1e-6);
    out.global_return = -p.f;
    if (p.f < best.f) best = p;
  }
  out.gains = GainsFromSearch(best.x);
  const eval::EpisodeRun run = Judge(start, out.gains);
  out.stable = run.metrics.stable;
  out.peak_abs_delta_rad = run.metrics.peak_abs_delta_rad;
  out.episode_return = o.stable_only ? run.metrics.episode_return : -best.f;
  return out;
}

}  // namespace aeropilot::tools
