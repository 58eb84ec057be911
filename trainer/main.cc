// aeropilot-train: learns the three-loop autopilot gains with DDPG (or its
// TD3 options) by talking to one or several aeropilot-env-servers.
//   aeropilot-train --config trainer/configs/aeropilot.yaml --target 127.0.0.1:50051 --out DIR
// Exit codes: 0 done (or stopped at run.max_wall_s), 1 runtime error, 2 usage
// error (a bad flag or value, a missing config, a config the server refuses,
// a non-empty --out without --resume or --force; one line naming the flag or
// field), 3 server lost past run.server_loss_timeout_s, 130 signal.
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "rpc/security_flags.h"
#include "trainer/config_flags.h"
#include "trainer/ddpg/config.h"
#include "trainer/trainer.h"

namespace {

void OnSignal(int) { aeropilot::trainer::RequestStop(); }

int Usage(const std::string& message) {
  std::cerr << "aeropilot-train: " << message << "\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace aeropilot;
  CLI::App app{"aeropilot-train: DDPG/TD3 trainer of the three-loop autopilot gains over gRPC"};
  std::string config_path, out_dir, resume_dir, log_level = "info";
  std::vector<std::string> targets;
  bool quiet = false, force = false;
  trainer::ConfigOverrides overrides;
  app.add_option("--config", config_path, "YAML config (trainer/configs/*.yaml)");
  app.add_option("--target", targets, "Env server HOST:PORT (repeatable)")->default_str("127.0.0.1:50051");
  app.add_option("--out", out_dir, "Output directory (must be empty for a new run)");
  app.add_option("--resume", resume_dir, "Continue the run in DIR from DIR/state.apck");
  app.add_flag("--force", force,
               "Start a new run in a non-empty --out: deletes its config.yaml, episodes.csv, "
               "summary.json, best_actor.apck, final_actor.apck, state.apck and actors/");
  app.add_flag("--quiet", quiet, "No progress line");
  app.add_option("--log-level", log_level, "spdlog level (trace..off)")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "err", "error", "critical", "off"}));
  trainer::AddConfigFlags(app, &overrides);
  rpc::ClientSecurityOptions security;
  rpc::AddClientSecurityFlags(app, &security);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return Usage(e.what());
  }
  spdlog::set_level(spdlog::level::from_str(log_level));
  if (targets.empty()) targets.push_back("127.0.0.1:50051");
  // Bad TLS / token settings are usage errors, not a lost server.
  if (auto channel = rpc::CreateClientChannel(targets.front(), security, {}); !channel.ok())
    return Usage(std::string(channel.status().message()));
  if (!resume_dir.empty()) {
    if (force) return Usage("--force: a resumed run keeps its outputs (leave out --force or --resume)");
    if (!out_dir.empty() && out_dir != resume_dir) return Usage("--out: must be the --resume directory (or left out)");
    out_dir = resume_dir;
    if (config_path.empty()) config_path = (std::filesystem::path(resume_dir) / "config.yaml").string();
  }
  if (config_path.empty()) return Usage("--config: a config file is needed (e.g. trainer/configs/aeropilot.yaml)");
  if (out_dir.empty()) return Usage("--out: an output directory is needed");
  absl::StatusOr<YAML::Node> root = ddpg::LoadConfigFile(config_path);
  if (!root.ok()) return Usage(std::string(root.status().message()));
  for (const auto& [path, value] : overrides)
    if (absl::Status s = ddpg::SetConfigValue(*root, path, value); !s.ok()) return Usage(std::string(s.message()));
  absl::StatusOr<ddpg::TrainerConfig> config = ddpg::ParseConfig(*root);
  if (!config.ok()) return Usage(std::string(config.status().message()));

  const trainer::StartMode start = !resume_dir.empty() ? trainer::StartMode::kResume
                                   : force             ? trainer::StartMode::kForce
                                                       : trainer::StartMode::kFresh;
  absl::StatusOr<std::unique_ptr<trainer::Trainer>> run =
      trainer::Trainer::Create(*config, {targets, out_dir, start, !quiet, security});
  if (!run.ok()) {
    if (run.status().code() == absl::StatusCode::kInvalidArgument) return Usage(std::string(run.status().message()));
    spdlog::error("{}", std::string(run.status().message()));
    return 1;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const absl::StatusOr<trainer::TrainResult> r = (*run)->Run();
  if (!r.ok()) {
    spdlog::error("{}", std::string(r.status().message()));
    return 1;
  }
  switch (r->reason) {
    case trainer::StopReason::kCompleted: return 0;
    case trainer::StopReason::kTimeLimit:
      spdlog::warn("{}", r->message);
      return 0;
    case trainer::StopReason::kServerLost:
      spdlog::error("{}", r->message);
      return 3;
    case trainer::StopReason::kInterrupted:
      spdlog::warn("{}; state saved in {}", r->message, out_dir);
      return 130;
  }
  return 0;
}
