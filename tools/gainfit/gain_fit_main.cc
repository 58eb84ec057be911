// aeropilot-gain-fit: the constant-gain rungs of the baseline ladder.
//  * the best single constant-gain vector over a set of envelope starts
//    (maximises the median shaped return), and
//  * per-episode optimal constant gains (an upper bound for constant gains):
//    per start, seeded differential evolution over the action space (sign-
//    aware, in log |K|) polished by a simplex, or (--per-episode-optimiser
//    nelder-mead) the simplex alone from the best vector; with --stable-only
//    the best constant gains that the evaluator's episode verdict calls
//    stable at that start.
// Runs in-process on the physics core; writes a JSON report.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>
#include <vector>

#include "server/sim/episode.h"
#include "server/sim/options.h"
#include "tools/gainfit/nelder_mead.h"
#include "tools/gainfit/per_episode_search.h"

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

using aeropilot::tools::GainsFromSearch;
using aeropilot::tools::SearchFromGains;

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
  bool per_episode = true, stable_only = false;
  std::optional<double> alpha_limit_deg, reward_floor, diverged_step_reward;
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
  app.add_flag("--stable-only", stable_only,
               "per-episode optimum over the gains the evaluator's episode verdict calls stable");
  // The episode's divergence rule (sim options; unset: none, as for the bound).
  app.add_option("--alpha-limit-deg", alpha_limit_deg, "|alpha| beyond this ends an episode");
  app.add_option("--reward-floor", reward_floor, "each step's reward is at least this");
  app.add_option("--diverged-step-reward", diverged_step_reward,
                 "charge per step not flown after an episode ends as diverged");
  app.add_option("--out", out_path, "JSON report");
  CLI11_PARSE(app, argc, argv);

  std::vector<EpisodeConfig> starts;
  for (int i = 0; i < count; ++i) {
    EpisodeRequest r;
    r.seed = seed + i;
    r.alpha_limit_deg = alpha_limit_deg;
    r.reward_floor = reward_floor;
    r.diverged_step_reward = diverged_step_reward;
    if (const auto status = aeropilot::sim::ValidateEpisodeRequest(r); !status.ok()) {
      std::cerr << "aeropilot-gain-fit: " << status.message() << "\n";
      return 2;
    }
    starts.push_back(aeropilot::sim::ResolveEpisodeConfig(r, 0));
  }
  nlohmann::json report;
  report["count"] = count;
  report["seed"] = seed;
  report["divergence"] = {{"alpha_limit_deg", alpha_limit_deg ? nlohmann::json(*alpha_limit_deg) : nullptr},
                          {"reward_floor", reward_floor ? nlohmann::json(*reward_floor) : nullptr},
                          {"diverged_step_reward", diverged_step_reward
                                                       ? nlohmann::json(*diverged_step_reward)
                                                       : nullptr}};
  report["tracking_definition"] = "not terminated and |a_z(2 s) - a_zc| < 0.2 |a_zc|";
  report["reference_constant"] = Summary(starts, {1.2, 0.01, 5, -0.25}, threads);

  // Objective: minus the median return over the starts.
  int n_eval = 0;
  auto objective = [&](const std::vector<double>& u) {
    std::vector<double> r(starts.size());
    const auto g = GainsFromSearch(u);
    ParallelFor(starts.size(), threads, [&](int i) { r[i] = Fly(starts[i], g).ret; });
    if (++n_eval % 50 == 0) std::cerr << "single-vector fit: " << n_eval << " evaluations\n";
    return -Median(r);
  };
  const auto fit = aeropilot::tools::NelderMead(objective, SearchFromGains({1.2, 0.01, 5, -0.25}),
                                                {0.3, 0.3, 0.3, 0.3}, evals, 1e-4);
  report["best_constant"] = Summary(starts, GainsFromSearch(fit.x), threads);
  report["best_constant"]["evaluations"] = fit.evaluations;
  std::cerr << "best constant: " << report["best_constant"].dump() << "\n";

  if (per_episode) {
    aeropilot::tools::PerEpisodeSearchOptions o;
    o.simplex_evaluations = nm_evals;
    o.global = optimiser == "de";
    o.de_evaluations = per_episode_evals;
    o.polish_evaluations = polish_evals;
    o.stable_only = stable_only;
    std::vector<aeropilot::tools::PerEpisodeOptimum> opt(starts.size());
    ParallelFor(starts.size(), threads, [&](int i) {
      auto oi = o;
      oi.de_seed = de_seed + i;
      opt[i] = aeropilot::tools::SearchEpisodeGains(starts[i], fit.x,
                                                    SearchFromGains({1.2, 0.01, 5, -0.25}), oi);
    });
    std::vector<double> best, local, global, peak_fin;
    std::vector<std::array<double, 4>> gains;
    std::vector<bool> stable;
    int n_stable = 0;
    for (const auto& p : opt) {
      best.push_back(p.episode_return);
      local.push_back(p.simplex_return);
      global.push_back(p.global_return);
      gains.push_back(p.gains);
      stable.push_back(p.stable);
      peak_fin.push_back(p.peak_abs_delta_rad);
      n_stable += p.stable;
    }
    nlohmann::json per;
    per["optimiser"] = optimiser;
    per["stable_only"] = stable_only;
    per["simplex_evaluations_per_episode"] = nm_evals;
    // Under --stable-only an unstable search result scores -1e6 - its peak fin.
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
    // The evaluator's verdict on each start's optimum (under --stable-only:
    // false means no stable candidate was found there).
    per["stable"] = stable;
    per["fraction_stable"] = double(n_stable) / starts.size();
    per["peak_abs_delta_rad"] = peak_fin;
    report["per_episode_optimum"] = per;
    std::cerr << "per-episode optimum median: " << Median(best) << ", stable at " << n_stable
              << " of " << starts.size() << " starts\n";
  }
  std::ofstream(out_path) << report.dump(2) << "\n";
  std::cout << "wrote " << out_path << "\n";
  return 0;
}
