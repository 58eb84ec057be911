// aeropilot-gain-fit: the constant-gain rungs of the baseline ladder.
//  * the best single constant-gain vector over a set of envelope starts
//    (maximises the median shaped return), and
//  * per-episode optimal constant gains (an upper bound for constant gains):
//    per start, seeded differential evolution over the action space (sign-
//    aware, in log |K|) polished by a simplex, or (--per-episode-optimiser
//    nelder-mead) the simplex alone from the best vector.
// Runs in-process on the physics core; writes a JSON report.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "server/sim/action_space.h"
#include "server/sim/episode.h"
#include "server/sim/options.h"
#include "tools/gainfit/differential_evolution.h"
#include "tools/gainfit/nelder_mead.h"

namespace {

using aeropilot::sim::Episode;
using aeropilot::sim::EpisodeConfig;
using aeropilot::sim::EpisodeRequest;

struct Outcome {
  double ret;
  bool finite;    // never terminated
  bool tracking;  // finite and |a_z - a_zc| < 20 % of a_zc at the end
};

Outcome Fly(const EpisodeConfig& c, const std::array<double, 4>& g) {
  Episode ep;
  ep.Reset(c);
  double ret = 0;
  aeropilot::sim::StepOutcome o;
  while (!ep.done()) ret += (o = ep.Step(g)).reward;
  const auto s = ep.Snapshot();
  const bool tracking =
      !o.terminated && std::fabs(s.az - c.command_mps2) < 0.2 * std::fabs(c.command_mps2);
  return {ret, !o.terminated, tracking};
}

// Sign-aware map from the search space: K_DC, K_A, K_I > 0 > K_g.
std::array<double, 4> Gains(const std::vector<double>& u) {
  return {std::exp(u[0]), std::exp(u[1]), std::exp(u[2]), -std::exp(u[3])};
}
std::vector<double> Unmap(const std::array<double, 4>& g) {
  return {std::log(g[0]), std::log(g[1]), std::log(g[2]), std::log(-g[3])};
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

template <class F>
void ParallelFor(int n, int threads, F&& body) {
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      for (int i = t; i < n; i += threads) body(i);
    });
  }
  for (auto& th : pool) th.join();
}

nlohmann::json Summary(const std::vector<EpisodeConfig>& starts, const std::array<double, 4>& g,
                       int threads) {
  std::vector<Outcome> out(starts.size());
  ParallelFor(starts.size(), threads, [&](int i) { out[i] = Fly(starts[i], g); });
  std::vector<double> r;
  int finite = 0, tracking = 0;
  for (const auto& o : out) r.push_back(o.ret), finite += o.finite, tracking += o.tracking;
  return {{"gains", g},
          {"median_return", Median(r)},
          {"fraction_finite", double(finite) / out.size()},
          {"fraction_tracking", double(tracking) / out.size()}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Fit the constant-gain baselines of the ladder over random envelope starts"};
  int count = 200, threads = 2, evals = 600, per_episode_evals = 600, polish_evals = 100,
      nm_evals = 300;
  uint64_t seed = 1000000, de_seed = 1;
  std::string optimiser = "de";
  bool per_episode = true;
  std::string out_path = "gain_fit.json";
  app.add_option("--count", count, "number of random envelope starts")->check(CLI::Range(1, 100000));
  app.add_option("--seed", seed, "episode i uses seed + i");
  app.add_option("--threads", threads)->check(CLI::Range(1, 256));
  app.add_option("--evals", evals, "Nelder-Mead evaluations for the single vector");
  app.add_option("--per-episode-evals", per_episode_evals,
                 "differential evolution evaluations per episode");
  app.add_option("--per-episode-nm-evals", nm_evals, "simplex evaluations per episode");
  app.add_option("--per-episode-optimiser", optimiser, "de | nelder-mead")
      ->check(CLI::IsMember({"de", "nelder-mead"}))->capture_default_str();
  app.add_option("--polish-evals", polish_evals, "simplex evaluations after the evolution");
  app.add_option("--de-seed", de_seed, "episode i's evolution uses de-seed + i");
  app.add_flag("!--no-per-episode", per_episode, "skip the per-episode optimum");
  app.add_option("--out", out_path, "JSON report");
  CLI11_PARSE(app, argc, argv);

  std::vector<EpisodeConfig> starts;
  for (int i = 0; i < count; ++i) {
    EpisodeRequest r;
    r.seed = seed + i;
    starts.push_back(aeropilot::sim::ResolveEpisodeConfig(r, 0));
  }
  nlohmann::json report;
  report["count"] = count;
  report["seed"] = seed;
  report["tracking_definition"] = "not terminated and |a_z(2 s) - a_zc| < 0.2 |a_zc|";
  report["reference_constant"] = Summary(starts, {1.2, 0.01, 5, -0.25}, threads);

  // Objective: minus the median return over the starts.
  int n_eval = 0;
  auto objective = [&](const std::vector<double>& u) {
    std::vector<double> r(starts.size());
    const auto g = Gains(u);
    ParallelFor(starts.size(), threads, [&](int i) { r[i] = Fly(starts[i], g).ret; });
    if (++n_eval % 50 == 0) std::cerr << "single-vector fit: " << n_eval << " evaluations\n";
    return -Median(r);
  };
  const auto fit = aeropilot::tools::NelderMead(objective, Unmap({1.2, 0.01, 5, -0.25}),
                                                {0.3, 0.3, 0.3, 0.3}, evals, 1e-4);
  report["best_constant"] = Summary(starts, Gains(fit.x), threads);
  report["best_constant"]["evaluations"] = fit.evaluations;
  std::cerr << "best constant: " << report["best_constant"].dump() << "\n";

  if (per_episode) {
    std::vector<double> best(starts.size());
    std::vector<std::array<double, 4>> gains(starts.size());
    // The search box: the action space's magnitudes (ActionSpace, SPEC) from
    // 1e-3 of the bound up to it, in log |K| (K_g < 0 by the map).
    std::vector<double> lower, upper;
    for (const auto& d : aeropilot::sim::ActionSpace(aeropilot::sim::ActionMode::kGains)) {
      upper.push_back(std::log(d.high));
      lower.push_back(std::log(1e-3 * d.high));
    }
    // Per start: the simplex from the best vector (the local search), and
    // (de) seeded differential evolution over the box, seeded with the best
    // and the textbook vectors, polished by a simplex; the better of the two.
    std::vector<double> local(starts.size()), global(starts.size());
    ParallelFor(starts.size(), threads, [&](int i) {
      auto f = [&](const std::vector<double>& u) { return -Fly(starts[i], Gains(u)).ret; };
      auto a = aeropilot::tools::NelderMead(f, fit.x, {0.3, 0.3, 0.3, 0.3}, nm_evals, 1e-6);
      local[i] = global[i] = -a.f;
      if (optimiser == "de") {
        aeropilot::tools::DifferentialEvolutionOptions o;
        o.max_evaluations = per_episode_evals;
        o.seed = de_seed + i;
        const auto d = aeropilot::tools::DifferentialEvolution(
            f, lower, upper, {fit.x, Unmap({1.2, 0.01, 5, -0.25})}, o);
        const auto p = aeropilot::tools::NelderMead(f, d.x, {0.1, 0.1, 0.1, 0.1}, polish_evals, 1e-6);
        global[i] = -p.f;
        if (p.f < a.f) a = p;
      }
      best[i] = -a.f;
      gains[i] = Gains(a.x);
    });
    nlohmann::json per;
    per["optimiser"] = optimiser;
    per["simplex_evaluations_per_episode"] = nm_evals;
    per["simplex_median_return"] = Median(local);
    if (optimiser == "de") {
      per["de_evaluations_per_episode"] = per_episode_evals;
      per["de_polish_evaluations_per_episode"] = polish_evals;
      per["de_seed"] = de_seed;
      per["de_median_return"] = Median(global);
    }
    per["median_return"] = Median(best);
    per["returns"] = best;
    per["gains"] = gains;
    report["per_episode_optimum"] = per;
    std::cerr << "per-episode optimum median: " << Median(best) << "\n";
  }
  std::ofstream(out_path) << report.dump(2) << "\n";
  std::cout << "wrote " << out_path << "\n";
  return 0;
}
