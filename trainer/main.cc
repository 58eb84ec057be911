// aeropilot-train: learns the three-loop autopilot gains with DDPG (or its
// TD3 options) by talking to one or several aeropilot-env-servers.
//   aeropilot-train --config trainer/configs/aeropilot.yaml --target 127.0.0.1:50051 --out DIR
// Exit codes: 0 done (or stopped at run.max_wall_s), 1 runtime error, 2 bad
// configuration, 3 server lost past run.server_loss_timeout_s, 130 signal.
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
}  // namespace

int main(int argc, char** argv) {
  using namespace aeropilot;
  CLI::App app{"aeropilot-train: DDPG/TD3 trainer of the three-loop autopilot gains over gRPC"};
  std::string config_path, out_dir, resume_dir, log_level = "info";
  std::vector<std::string> targets;
  bool quiet = false;
  trainer::ConfigOverrides overrides;
  app.add_option("--config", config_path, "YAML config (trainer/configs/*.yaml)");
  app.add_option("--target", targets, "Env server HOST:PORT (repeatable)")->default_str("127.0.0.1:50051");
  app.add_option("--out", out_dir, "Output directory");
  app.add_option("--resume", resume_dir, "Continue the run in DIR from DIR/state.apck");
  app.add_flag("--quiet", quiet, "No progress line");
  app.add_option("--log-level", log_level, "spdlog level (trace..off)");
  trainer::AddConfigFlags(app, &overrides);
  rpc::ClientSecurityOptions security;
  rpc::AddClientSecurityFlags(app, &security);
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::from_str(log_level));
  if (targets.empty()) targets.push_back("127.0.0.1:50051");
  {
    // Bad TLS / token settings are configuration errors, not a lost server.
    std::string error;
    if (!rpc::CreateClientChannel(targets.front(), security, {}, &error)) {
      std::cerr << error << "\n";
      return 2;
    }
  }

  ddpg::TrainerConfig config;
  try {
    if (!resume_dir.empty()) {
      if (!out_dir.empty() && out_dir != resume_dir) {
        std::cerr << "--out: must be the --resume directory (or left out)\n";
        return 2;
      }
      out_dir = resume_dir;
      if (config_path.empty()) config_path = (std::filesystem::path(resume_dir) / "config.yaml").string();
    }
    if (config_path.empty()) {
      std::cerr << "--config: a config file is needed (e.g. trainer/configs/aeropilot.yaml)\n";
      return 2;
    }
    if (out_dir.empty()) {
      std::cerr << "--out: an output directory is needed\n";
      return 2;
    }
    YAML::Node root = ddpg::LoadConfigFile(config_path);
    for (const auto& [path, value] : overrides) ddpg::SetConfigValue(root, path, value);
    config = ddpg::ParseConfig(root);
  } catch (const ddpg::ConfigError& e) {
    std::cerr << "config error: " << e.what() << "\n";
    return 2;
  }

  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  try {
    trainer::TrainerOptions options{targets, out_dir, !resume_dir.empty(), !quiet, security};
    const trainer::TrainResult r = trainer::Train(config, options);
    switch (r.reason) {
      case trainer::StopReason::kCompleted: return 0;
      case trainer::StopReason::kTimeLimit:
        spdlog::warn("{}", r.message);
        return 0;
      case trainer::StopReason::kServerLost:
        spdlog::error("{}", r.message);
        return 3;
      case trainer::StopReason::kInterrupted:
        spdlog::warn("{}; state saved in {}", r.message, out_dir);
        return 130;
    }
  } catch (const ddpg::ConfigError& e) {
    std::cerr << "config error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
