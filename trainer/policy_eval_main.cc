// aeropilot-policy-eval: flies a policy checkpoint (or constant gains) over a
// fixed set of random envelope starts through an env server and reports the
// shaped return per start and its distribution, so trained policies and the
// constant-gain baselines are compared on the same starts.
//   aeropilot-policy-eval --target HOST:PORT --policy DIR/best_actor.apck --out eval.json
//   aeropilot-policy-eval --target HOST:PORT --gains 1.096,0.0092,8.84,-0.256
// Start i uses seed --seed + i (the project's evaluation set is 1000000..,
// docs/baselines.md), kept apart from training seeds. As in training, a step
// reward is floored at -penalty, and a diverged episode (|alpha| beyond the
// limit or a non-finite state) ends with -penalty per remaining step;
// "stable" means neither happened.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <numbers>
#include <optional>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "rpc/security_flags.h"
#include "trainer/env_session.h"
#include "nn/policy.h"

namespace {

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double f = pos - i;
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace aeropilot;
  CLI::App app{"aeropilot-policy-eval: a policy or constant gains over fixed envelope starts"};
  std::string target = "127.0.0.1:50051", policy_path, gains_text, out_path, reward = "shaped";
  uint64_t seed = 1000000;
  int count = 200, substeps = 5, max_steps = 200;
  double alpha_max_deg = 60.0, penalty = 10.0;
  app.add_option("--target", target, "Env server HOST:PORT");
  aeropilot::rpc::ClientSecurityOptions security;
  aeropilot::rpc::AddClientSecurityFlags(app, &security);
  auto* p = app.add_option("--policy", policy_path, "Policy checkpoint (*.apck)");
  app.add_option("--gains", gains_text, "Constant gains K_DC,K_A,K_I,K_g instead of a policy")->excludes(p);
  app.add_option("--count", count, "Number of starts")->check(CLI::Range(1, 4096));
  app.add_option("--seed", seed, "Seed of start 0 (start i: seed + i)");
  app.add_option("--reward", reward, "shaped | unshaped")->check(CLI::IsMember({"shaped", "unshaped"}));
  app.add_option("--substeps", substeps, "RK4 substeps")->check(CLI::Range(1, 1000));
  app.add_option("--divergence-alpha-deg", alpha_max_deg, "Divergence: |alpha| beyond this");
  app.add_option("--divergence-penalty", penalty,
                 "Per-step reward floor and per-remaining-step penalty of a diverged episode");
  app.add_option("--out", out_path, "JSON report (default: stdout)");
  CLI11_PARSE(app, argc, argv);

  std::optional<nn::Policy> policy;
  std::vector<double> gains;
  try {
    if (!policy_path.empty()) {
      absl::StatusOr<nn::Policy> loaded = nn::Policy::Load(policy_path);
      if (!loaded.ok()) throw std::runtime_error(std::string(loaded.status().message()));
      policy.emplace(*std::move(loaded));
      if (policy->action_mode() != nn::ActionMode::kGains)
        throw std::runtime_error("--policy: only gains-mode policies");
    } else if (!gains_text.empty()) {
      std::stringstream s(gains_text);
      for (std::string x; std::getline(s, x, ',');) gains.push_back(std::stod(x));
      if (gains.size() != 4) throw std::runtime_error("--gains: need 4 comma-separated values");
    } else {
      throw std::runtime_error("--policy or --gains is needed");
    }
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 2;
  }

  trainer::EnvSession session(target, security);
  if (absl::Status s = session.Open(std::chrono::seconds(5)); !s.ok()) {
    std::cerr << s.message() << "\n";
    return 1;
  }
  v1::SessionRequest req;
  v1::SessionResponse resp;
  for (int i = 0; i < count; ++i) {
    auto* item = req.mutable_reset()->add_episodes();
    auto* o = item->mutable_options();
    o->set_seed(seed + i);
    o->set_reward(reward == "unshaped" ? v1::REWARD_VARIANT_UNSHAPED : v1::REWARD_VARIANT_SHAPED);
    o->set_action_mode(v1::ACTION_MODE_GAINS);
    o->set_substeps(substeps);
    o->set_max_steps(max_steps);
  }
  if (absl::Status s = session.Call(&req, &resp); !s.ok()) {
    std::cerr << "reset: " << s.message() << "\n";
    return 1;
  }
  struct Ep {
    uint64_t id;
    std::vector<double> obs;
    double ret = 0, final_az = 0, az_cmd = 0;
    bool live = true, diverged = false, clipped = false, finite = true;
    int steps = 0;
    std::array<double, 4> gain_sum{};
    double alpha0_deg, mach0, h0_m;
    uint64_t seed;
  };
  std::vector<Ep> eps(count);
  for (int i = 0; i < count; ++i) {
    const auto& r = resp.reset().episodes(i);
    eps[i].id = r.episode_id();
    eps[i].obs.assign(r.observation().begin(), r.observation().end());
    eps[i].alpha0_deg = r.options().alpha0_deg();
    eps[i].mach0 = r.options().mach0();
    eps[i].h0_m = r.options().h0_m();
    eps[i].seed = r.seed();
  }
  const double alpha_max = alpha_max_deg * std::numbers::pi / 180.0;
  for (int step = 0; step < max_steps; ++step) {
    std::vector<int> live;
    for (int i = 0; i < count; ++i)
      if (eps[i].live) live.push_back(i);
    if (live.empty()) break;
    Eigen::MatrixXd actions(4, live.size());
    if (policy) {
      Eigen::MatrixXd obs(3, live.size());
      for (size_t j = 0; j < live.size(); ++j)
        for (int k = 0; k < 3; ++k) obs(k, j) = eps[live[j]].obs[k];
      actions = policy->ActBatch(obs);
    } else {
      for (size_t j = 0; j < live.size(); ++j)
        for (int k = 0; k < 4; ++k) actions(k, j) = gains[k];
    }
    req.Clear();
    for (size_t j = 0; j < live.size(); ++j) {
      auto* item = req.mutable_step()->add_steps();
      item->set_episode_id(eps[live[j]].id);
      for (int k = 0; k < 4; ++k) {
        item->add_action(actions(k, j));
        eps[live[j]].gain_sum[k] += actions(k, j);
      }
    }
    if (absl::Status s = session.Call(&req, &resp); !s.ok()) {
      std::cerr << "step: " << s.message() << "\n";
      return 1;
    }
    for (size_t j = 0; j < live.size(); ++j) {
      Ep& e = eps[live[j]];
      const auto& r = resp.step().results(j);
      e.obs.assign(r.observation().begin(), r.observation().end());
      ++e.steps;
      double rew = r.reward();
      const bool finite = std::isfinite(rew) && std::isfinite(r.state().alpha()) && !r.terminated();
      if (!finite) e.finite = false;
      if (finite && rew < -penalty) {
        e.clipped = true;
        rew = -penalty;
      }
      if (!finite || std::abs(r.state().alpha()) > alpha_max) {
        e.diverged = true;
        e.live = false;
        e.ret += (finite ? rew : -penalty) - penalty * (max_steps - e.steps);
        continue;
      }
      e.ret += rew;
      e.final_az = r.state().az();
      e.az_cmd = r.state().az_cmd();
      if (r.truncated() || e.steps >= max_steps) e.live = false;
    }
  }
  nlohmann::json j;
  std::vector<double> returns, stable_returns, corner, rest;
  int stable = 0, tracking = 0;
  j["episodes"] = nlohmann::json::array();
  for (const Ep& e : eps) {
    const bool ok = !e.diverged && !e.clipped;
    const bool tracks = !e.diverged && std::abs(e.final_az - e.az_cmd) < 0.2 * std::abs(e.az_cmd);
    returns.push_back(e.ret);
    stable += ok ? 1 : 0;
    tracking += tracks ? 1 : 0;
    (e.mach0 < 2.5 && e.h0_m > 11500 ? corner : rest).push_back(e.ret);
    std::vector<double> mean_gains;
    for (double g : e.gain_sum) mean_gains.push_back(g / std::max(1, e.steps));
    j["episodes"].push_back({{"seed", e.seed}, {"alpha0_deg", e.alpha0_deg}, {"mach0", e.mach0},
                             {"h0_m", e.h0_m}, {"return", e.ret}, {"stable", ok}, {"diverged", e.diverged},
                             {"tracking", tracks}, {"steps", e.steps}, {"mean_gains", mean_gains}});
  }
  j["source"] = policy ? nlohmann::json{{"policy", policy_path}, {"info", policy->info()}}
                       : nlohmann::json{{"gains", gains}};
  j["starts"] = {{"count", count}, {"seed", seed}, {"reward", reward}, {"substeps", substeps}};
  j["divergence"] = {{"alpha_max_deg", alpha_max_deg}, {"penalty_per_step", penalty}};
  j["median_return"] = Quantile(returns, 0.5);
  j["mean_return"] = [&] { double s = 0; for (double r : returns) s += r; return s / returns.size(); }();
  j["p10_return"] = Quantile(returns, 0.1);
  j["p90_return"] = Quantile(returns, 0.9);
  j["fraction_stable"] = static_cast<double>(stable) / count;
  j["fraction_tracking"] = static_cast<double>(tracking) / count;
  j["low_q_corner"] = {{"definition", "M0 < 2.5 and h0 > 11500 m"}, {"count", corner.size()},
                       {"median_return", Quantile(corner, 0.5)}};
  j["rest"] = {{"count", rest.size()}, {"median_return", Quantile(rest, 0.5)}};
  const std::string text = j.dump(2) + "\n";
  if (out_path.empty()) {
    std::cout << text;
  } else {
    std::ofstream(out_path) << text;
    std::cout << "median " << j["median_return"] << " stable " << j["fraction_stable"] << " tracking "
              << j["fraction_tracking"] << " -> " << out_path << "\n";
  }
  return 0;
}
