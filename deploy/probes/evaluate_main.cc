// aeropilot-evaluate: one EvalService.Evaluate call, the project's C++
// evaluation client (the runtime image has no Python): a trainer actor
// checkpoint sent as bytes, constant gains, or the server's gain-scheduled
// baseline, flown over the starts with env seeds --seed .. --seed+count-1
// (the project's evaluation set is 1000000..1000199, docs/baselines.md), each
// resolved by the sim as sim::ResolveEpisodeConfig with that seed, and ended
// by the trainer's divergence rule (--alpha-limit-deg, --reward-floor,
// --diverged-step-reward). Prints (or writes to --out) the server's summary
// as JSON, with --episodes also every episode's start and metrics.
// Exit 0 when the call succeeds (and, with --min-fraction-stable, enough
// episodes stayed stable); 1 otherwise; 2 on a usage error or bad security
// settings. Takes the client security flags of aeropilot-train.
//   aeropilot-evaluate --address HOST:PORT --checkpoint DIR/final_actor.apck --count 200
//   aeropilot-evaluate --address HOST:PORT --gains 1.2,0.01,5,-0.25 --episodes --out e.json
#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "aeropilot/v1/eval.grpc.pb.h"
#include "deploy/probes/health_check.h"
#include "rpc/client_security.h"
#include "rpc/security_flags.h"

namespace {

int Usage(const std::string& message) {
  std::fprintf(stderr, "aeropilot-evaluate: %s\n", message.c_str());
  return 2;
}

nlohmann::json MetricsJson(const aeropilot::v1::EpisodeMetrics& m) {
  return {{"return", m.episode_return()},
          {"stable", m.stable()},
          {"terminated", m.terminated()},
          {"rise_time_s", m.rise_time_s()},
          {"overshoot_pct", m.overshoot_pct()},
          {"undershoot_pct", m.undershoot_pct()},
          {"settling_time_s", m.settling_time_s()},
          {"steady_state_error_pct", m.steady_state_error_pct()},
          {"final_error_pct", m.final_error_pct()},
          {"peak_abs_delta_rad", m.peak_abs_delta_rad()},
          {"peak_abs_delta_dot_rad_s", m.peak_abs_delta_dot_rad_s()}};
}

}  // namespace

int main(int argc, char** argv) {
  std::string address = "127.0.0.1:50052";
  std::string checkpoint, gains_text, reward = "shaped", out_path;
  bool baseline = false, episodes = false;
  unsigned count = 20, substeps = 5;
  uint64_t seed = 1000000;
  double alpha_limit_deg = 60.0, reward_floor = -10.0, diverged_step_reward = -10.0;
  std::optional<unsigned> decision_interval;
  double timeout_s = 60.0;
  double min_fraction_stable = -1.0;

  CLI::App app{"Evaluate a trainer checkpoint, constant gains or the baseline on an aeropilot "
               "eval server"};
  app.add_option("--address", address, "eval server HOST:PORT")->capture_default_str();
  auto* ckpt = app.add_option("--checkpoint", checkpoint, "actor checkpoint file (sent as bytes)")
                   ->check(CLI::ExistingFile);
  auto* gains = app.add_option("--gains", gains_text, "constant gains K_DC,K_A,K_I,K_g");
  auto* base = app.add_flag("--baseline", baseline, "evaluate the server's gain-scheduled baseline");
  ckpt->excludes(base)->excludes(gains);
  gains->excludes(base);
  app.add_option("--count", count, "number of starts")
      ->check(CLI::Range(1u, 100000u))
      ->capture_default_str();
  app.add_option("--seed", seed, "env seed of start 0 (start i: seed + i)")->capture_default_str();
  app.add_option("--reward", reward, "shaped | unshaped")
      ->check(CLI::IsMember({"shaped", "unshaped"}))
      ->capture_default_str();
  app.add_option("--substeps", substeps, "RK4 substeps per 0.01 s control step")
      ->check(CLI::Range(1u, 1000u))
      ->capture_default_str();
  app.add_option("--alpha-limit-deg", alpha_limit_deg, "|alpha| beyond this ends an episode as diverged")
      ->capture_default_str();
  app.add_option("--reward-floor", reward_floor, "each step's reward is at least this")
      ->capture_default_str();
  app.add_option("--diverged-step-reward", diverged_step_reward,
                 "reward of a diverged episode per step it did not fly")
      ->capture_default_str();
  app.add_option("--decision-interval", decision_interval,
                 "control steps each decision is held (default: the policy's own)")
      ->check(CLI::Range(1u, 1000u));
  app.add_flag("--episodes", episodes, "include every episode's start and metrics");
  app.add_option("--out", out_path, "write the JSON here (default: stdout)");
  app.add_option("--timeout-s", timeout_s, "deadline of the call")
      ->check(CLI::Range(0.1, 86400.0))
      ->capture_default_str();
  app.add_option("--min-fraction-stable", min_fraction_stable,
                 "fail unless at least this fraction of episodes is stable (default: no check)")
      ->check(CLI::Range(0.0, 1.0));
  aeropilot::rpc::ClientSecurityOptions security;
  aeropilot::rpc::AddClientSecurityFlags(app, &security);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return Usage(e.what());
  }

  aeropilot::v1::EvaluateRequest request;
  auto* policy = request.mutable_policy();
  if (baseline) {
    policy->set_name("baseline");
    policy->mutable_baseline();
  } else if (!gains_text.empty()) {
    std::vector<double> g;
    std::stringstream s(gains_text);
    for (std::string x; std::getline(s, x, ',');) {
      char* end = nullptr;
      g.push_back(std::strtod(x.c_str(), &end));
      if (x.empty() || *end != '\0') return Usage("--gains: '" + x + "' is not a number");
    }
    if (g.size() != 4) return Usage("--gains: need 4 comma-separated values K_DC,K_A,K_I,K_g");
    auto* c = policy->mutable_constant_gains();
    c->set_k_dc(g[0]);
    c->set_k_a(g[1]);
    c->set_k_i(g[2]);
    c->set_k_g(g[3]);
    policy->set_name("gains:" + gains_text);
  } else if (!checkpoint.empty()) {
    std::ifstream in(checkpoint, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (!in.good() && !in.eof()) {
      std::fprintf(stderr, "aeropilot-evaluate: --checkpoint: cannot read %s\n", checkpoint.c_str());
      return 1;
    }
    policy->set_name(checkpoint);
    policy->set_checkpoint(std::move(bytes));
  } else {
    return Usage("give --checkpoint FILE, --gains K_DC,K_A,K_I,K_g or --baseline");
  }
  if (decision_interval) policy->set_decision_interval(*decision_interval);
  // Every option the starts share goes in `defaults`; each start only names
  // its seed, so the server resolves it exactly as the env server would.
  auto* d = request.mutable_defaults();
  d->set_reward(reward == "unshaped" ? aeropilot::v1::REWARD_VARIANT_UNSHAPED
                                     : aeropilot::v1::REWARD_VARIANT_SHAPED);
  d->set_substeps(substeps);
  d->set_alpha_limit_deg(alpha_limit_deg);
  d->set_reward_floor(reward_floor);
  d->set_diverged_step_reward(diverged_step_reward);
  for (unsigned i = 0; i < count; ++i) request.add_scenarios()->set_seed(seed + i);
  request.set_include_episodes(episodes);

  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(256 << 20);
  auto made = aeropilot::rpc::CreateClientChannel(address, security, args);
  if (!made.ok()) return Usage(std::string(made.status().message()));
  const std::shared_ptr<grpc::Channel> channel = *std::move(made);
  auto stub = aeropilot::v1::EvalService::NewStub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::milliseconds(static_cast<long>(timeout_s * 1000)));
  context.set_wait_for_ready(true);
  auto reader = stub->Evaluate(&context, request);
  aeropilot::v1::EvaluateResponse response;
  aeropilot::v1::EvaluateResult result;
  bool have_result = false;
  while (reader->Read(&response)) {
    if (response.has_result()) {
      result = response.result();
      have_result = true;
    }
  }
  const grpc::Status status = reader->Finish();
  if (!status.ok()) {
    std::fprintf(stderr, "aeropilot-evaluate: Evaluate failed: code %d: %s%s\n",
                 static_cast<int>(status.error_code()), status.error_message().c_str(),
                 aeropilot::deploy::ConnectionHint(channel).c_str());
    return 1;
  }
  if (!have_result) {
    std::fprintf(stderr, "aeropilot-evaluate: the stream ended without a result\n");
    return 1;
  }
  const auto& summary = result.summary();
  nlohmann::json out = {
      {"policy", result.policy_name()},
      {"decision_interval", result.decision_interval()},
      {"starts", {{"count", count}, {"seed", seed}, {"reward", reward}, {"substeps", substeps}}},
      {"divergence",
       {{"alpha_limit_deg", alpha_limit_deg},
        {"reward_floor", reward_floor},
        {"diverged_step_reward", diverged_step_reward}}},
      {"episodes", summary.episodes()},
      {"diverged", summary.diverged()},
      {"fraction_stable", summary.fraction_stable()},
      {"median_return", summary.median_return()}};
  // Over the episodes that did not diverge ("diverged" of them left out).
  for (const auto& m : summary.metrics()) {
    out["metrics"][m.metric()] = {{"median", m.median()}, {"p10", m.p10()}, {"p90", m.p90()},
                                  {"worst", m.worst()},   {"mean", m.mean()}};
  }
  if (episodes) {
    out["per_episode"] = nlohmann::json::array();
    for (const auto& e : result.episodes()) {
      nlohmann::json j = MetricsJson(e.metrics());
      j["seed"] = e.options().seed();
      j["alpha0_deg"] = e.options().alpha0_deg();
      j["mach0"] = e.options().mach0();
      j["h0_m"] = e.options().h0_m();
      out["per_episode"].push_back(std::move(j));
    }
  }
  // Non-finite values (a median of +inf: never settled) come out as null.
  const std::string text = out.dump(2) + "\n";
  if (out_path.empty()) {
    std::fputs(text.c_str(), stdout);
  } else {
    std::ofstream f(out_path);
    f << text;
    f.close();
    if (!f) {
      std::fprintf(stderr, "aeropilot-evaluate: --out: cannot write %s\n", out_path.c_str());
      return 1;
    }
    std::printf("median %.6g stable %.4g -> %s\n", summary.median_return(),
                summary.fraction_stable(), out_path.c_str());
  }
  if (summary.episodes() != count) {
    std::fprintf(stderr, "aeropilot-evaluate: %u episodes evaluated, %u requested\n",
                 summary.episodes(), count);
    return 1;
  }
  if (min_fraction_stable >= 0 && summary.fraction_stable() < min_fraction_stable) {
    std::fprintf(stderr, "aeropilot-evaluate: fraction stable %.3f below %.3f\n",
                 summary.fraction_stable(), min_fraction_stable);
    return 1;
  }
  return 0;
}
