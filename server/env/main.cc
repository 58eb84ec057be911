// aeropilot-env-server: hosts many concurrent airframe episodes behind the
// aeropilot.v1.EnvService gRPC API (plus grpc.health.v1 and reflection, and
// DeepMind's dm_env_rpc.v1.Environment when built with it).
//
//   aeropilot-env-server --address 127.0.0.1:0
// prints "listening on 127.0.0.1:PORT" on stdout once it serves (then, with
// --metrics-address, "metrics on http://IP:PORT/metrics"); logs go to stderr. SIGINT/SIGTERM: health NOT_SERVING, --drain-s pause, then a graceful
// shutdown that lets running calls finish for --shutdown-grace-s; exit 0.
#include <pthread.h>
#include <signal.h>

#include <chrono>
#include <iostream>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "metrics/metrics_flags.h"
#include "rpc/listener.h"
#include "rpc/security_flags.h"
#include "rpc/server_limits.h"
#include "rpc/shutdown_flags.h"
#include "server/env/env_server.h"
#ifdef AEROPILOT_WITH_DM_ENV_RPC
#include "server/dm_env_rpc/environment_service.h"
#endif

int main(int argc, char** argv) {
  using aeropilot::env::EnvServerConfig;
  EnvServerConfig config;
  std::string log_level = "info";
  aeropilot::rpc::ShutdownOptions shutdown;
  int port = -1;

  CLI::App app{"aeropilot environment server (aeropilot.v1.EnvService over gRPC)"};
  app.set_config("--config", "", "TOML/INI file with any of these options (flag names as keys)");
  app.add_option("--address", config.address, "HOST:PORT to listen on (port 0 picks a free port), or unix:PATH (a Unix domain "
                 "socket, removed on shutdown)")
      ->capture_default_str();
  app.add_option("--port", port, "Port, overriding the one in a HOST:PORT --address (refused with unix:)")
      ->check(CLI::Range(0, 65535));
  app.add_option("--threads", config.threads,
                 "Stepping worker threads (0: one per hardware thread)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1024));
  app.add_option("--max-episodes", config.limits.max_episodes, "Live episodes per server")
      ->capture_default_str();
  app.add_option("--max-episodes-per-session", config.limits.max_episodes_per_session,
                 "Live episodes per Session stream")
      ->capture_default_str();
  app.add_option("--max-batch", config.limits.max_batch, "Items per Reset/Step/Close request")
      ->capture_default_str();
  app.add_option("--idle-expiry-s", config.limits.idle_expiry_s,
                 "Seconds after which an idle unary-Reset episode is freed (inf: never)")
      ->capture_default_str();
  app.add_option("--max-message-bytes", config.limits.max_message_bytes,
                 "Max gRPC message size, received and sent")
      ->capture_default_str();
  app.add_option("--max-request-substeps", config.limits.max_request_substeps,
                 "Work of one Reset/Step: the sum over its episodes of their substeps "
                 "(RESOURCE_EXHAUSTED past it)")
      ->capture_default_str();
  app.add_option("--session-idle-timeout-s", config.limits.session_idle_timeout_s,
                 "A Session stream that sends nothing this long is ended, its episodes freed "
                 "(inf: never)")
      ->capture_default_str();
  app.add_option("--session-reclaim-idle-s", config.limits.session_reclaim_idle_s,
                 "When the server is full, Session streams idle this long are ended for room "
                 "(inf: never)")
      ->capture_default_str();
  app.add_option("--request-threads", config.request_threads,
                 "Threads that run heavy requests (each waits for its slices); at most this many "
                 "heavy requests run at once, in turn across clients")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  app.add_option("--slice-substeps", config.slice_substeps,
                 "Heavy requests step in slices of about this much work (substeps), handed out "
                 "round-robin across clients")
      ->capture_default_str();
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, critical, off")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_option("--server-id", config.server_id, "Identity reported by Stats (default: host name)");
  aeropilot::metrics::AddMetricsFlags(app, &config.metrics_address);
  aeropilot::rpc::AddShutdownFlags(app, &shutdown);
  aeropilot::rpc::AddServerSecurityFlags(app, &config.security);
  aeropilot::rpc::AddServerLimitFlags(app, &config.transport);
  CLI11_PARSE(app, argc, argv);

  auto logger = spdlog::stderr_color_mt("env");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(log_level));

  if (port >= 0) {
    if (aeropilot::rpc::IsUnixSocketAddress(config.address)) {
      spdlog::critical("port: --address {} is a Unix socket, which has no port to override",
                       config.address);
      return 1;
    }
    if (auto address = aeropilot::env::ParseAddress(config.address); address.ok()) {
      config.address = address->host + ":" + std::to_string(port);
    }
  }

  // Block the shutdown signals in every thread (gRPC's included, which start
  // below) and wait for them here.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  aeropilot::env::ConfigureProcess();
  aeropilot::env::EnvServer server(config);
#ifdef AEROPILOT_WITH_DM_ENV_RPC
  server.AddService(aeropilot::dm_env_rpc::MakeEnvironmentService);
#endif
  if (const absl::Status started = server.Start(); !started.ok()) {
    spdlog::critical("{}", std::string(started.message()));
    return 1;
  }
  spdlog::info("aeropilot-env-server on {}: {} episodes max ({} per session), batch {}, "
               "idle expiry {} s, {} worker threads",
               server.address(), config.limits.max_episodes,
               config.limits.max_episodes_per_session, config.limits.max_batch,
               config.limits.idle_expiry_s, server.core().workers());
  spdlog::info("access: {}", aeropilot::rpc::DescribeServerSecurity(config.security));
  spdlog::info("transport: {}", aeropilot::rpc::DescribeServerLimits(config.transport));
  if (const std::string warning = aeropilot::rpc::ExposureWarning(config.security, config.address);
      !warning.empty()) {
    spdlog::warn("{}", warning);
  }
  std::cout << "listening on " << server.address() << std::endl;
  if (!server.metrics_address().empty()) {
    std::cout << "metrics on http://" << server.metrics_address() << "/metrics" << std::endl;
  }

  int sig = 0;
  sigwait(&signals, &sig);
  spdlog::info("signal {}: health NOT_SERVING, shutting down", sig);
  server.SetServing(false);
  std::this_thread::sleep_for(shutdown.drain());
  server.Shutdown(shutdown.grace());
  server.Wait();
  spdlog::info("stopped");
  return 0;
}
