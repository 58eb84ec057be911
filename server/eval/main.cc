// aeropilot-eval-server: the EvalService on 127.0.0.1:50052 by default;
// SIGTERM / SIGINT: health NOT_SERVING, a --drain-s pause for load balancers,
// then in-flight calls get --shutdown-grace-s to finish before they are
// cancelled (which stops their work); exit 0.
#include <csignal>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include "rpc/call_admission.h"
#include "rpc/listener.h"
#include "rpc/parse_status_interceptor.h"
#include "rpc/security_flags.h"
#include "rpc/server_limits.h"
#include "rpc/shutdown_flags.h"
#include "rpc/server_security.h"
#include "server/eval/eval_service.h"
#include "server/eval/gain_table.h"

int main(int argc, char** argv) {
  // Signals are taken by one thread with sigwait, never in a handler; block
  // them before any thread (gRPC's included) exists so that all inherit it.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  CLI::App app{"aeropilot evaluation service (EvalService)"};
  std::string address = "127.0.0.1:50052";
  std::string baseline_table = aeropilot::eval::DefaultBaselineTablePath();
  aeropilot::eval::EvalServiceOptions opt;
  opt.threads_per_request = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int max_message_mb = 256;
  aeropilot::rpc::ShutdownOptions shutdown;
  aeropilot::rpc::ServerSecurityOptions security;
  // Evaluations are long sync-API calls, each with its own worker threads;
  // responses up to --max-message-mb must fit the unsent-bytes budget.
  aeropilot::rpc::ServerLimits transport;
  transport.max_calls = 256;
  transport.max_health_watches = 64;
  transport.max_unsent_bytes_per_connection = 256ull << 20;
  transport.max_unsent_bytes = 768ull << 20;
  app.add_option("--address", address, "HOST:PORT to listen on")->capture_default_str();
  app.add_option("--baseline-table", baseline_table, "gain table of the baseline policy (CSV)")
      ->capture_default_str();
  app.add_option("--threads-per-request", opt.threads_per_request,
                 "worker threads of one Evaluate/Robustness/Margins call")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app.add_option("--max-episodes", opt.max_episodes, "episodes or samples per request")
      ->check(CLI::Range(1u, 10000000u))
      ->capture_default_str();
  app.add_option("--max-trajectories", opt.max_trajectories,
                 "episodes with trajectories per request")
      ->capture_default_str();
  app.add_option("--max-message-mb", max_message_mb, "largest response message [MiB]")
      ->check(CLI::Range(4, 2047))
      ->capture_default_str();
  app.add_flag("--allow-checkpoint-paths", opt.allow_checkpoint_paths,
               "let Policy.checkpoint_path read files on this server");
  aeropilot::rpc::AddShutdownFlags(app, &shutdown);
  aeropilot::rpc::AddServerSecurityFlags(app, &security);
  aeropilot::rpc::AddServerLimitFlags(app, &transport);
  CLI11_PARSE(app, argc, argv);
  if (auto valid = aeropilot::rpc::ValidateServerLimits(
          transport, static_cast<uint64_t>(max_message_mb) << 20);
      !valid.ok()) {
    spdlog::error("{}", std::string(valid.message()));
    return 2;
  }

  // Installed layouts (the container) ship the table beside the binary:
  // <prefix>/bin/aeropilot-eval-server and <prefix>/share/aeropilot/.
  if (app.count("--baseline-table") == 0 && !std::filesystem::exists(baseline_table)) {
    const auto exe = std::filesystem::read_symlink("/proc/self/exe");
    const auto installed = exe.parent_path().parent_path() / "share/aeropilot/baseline_gains.csv";
    if (std::filesystem::exists(installed)) baseline_table = installed.string();
  }
  auto baseline = aeropilot::eval::LoadBaselinePolicy(baseline_table);
  if (!baseline.ok()) {
    spdlog::error("--baseline-table: {}", std::string(baseline.status().message()));
    return 2;
  }
  opt.baseline = *std::move(baseline);
  auto creds = aeropilot::rpc::MakeServerCredentials(security, address);
  if (!creds.ok()) {
    spdlog::error("{}", std::string(creds.status().message()));
    return 2;
  }

  aeropilot::eval::EvalServiceImpl service(opt);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  auto listener = aeropilot::rpc::Listener::Bind(address, transport, *creds, builder);
  if (!listener.ok()) {
    spdlog::error("--address: {}", std::string(listener.status().message()));
    return 1;
  }
  const int port = (*listener)->port();
  builder.SetMaxSendMessageSize(max_message_mb * 1024 * 1024);
  builder.RegisterService(&service);
  aeropilot::rpc::ApplyServerLimits(transport, builder);
  aeropilot::rpc::CallAdmission admission(transport);
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(admission.MakeInterceptorFactory());
  interceptors.push_back(aeropilot::rpc::MakeParseStatusInterceptorFactory());
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server) {
    spdlog::error("--address: cannot start the gRPC server on {}", address);
    return 1;
  }
  (*listener)->Start();
  // "listening on HOST:PORT" with the bound port (scripts and tests parse it).
  const std::string host = address.substr(0, address.rfind(':'));
  spdlog::info("aeropilot-eval-server listening on {}:{}, {}, baseline {}", host, port,
               aeropilot::rpc::DescribeServerSecurity(security), baseline_table);
  spdlog::info("transport: {}", aeropilot::rpc::DescribeServerLimits(transport));
  if (const std::string warning = aeropilot::rpc::ExposureWarning(security, address);
      !warning.empty()) {
    spdlog::warn("{}", warning);
  }

  std::thread waiter([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    spdlog::info("signal {}: health NOT_SERVING, shutting down", sig);
    if (auto* health = server->GetHealthCheckService()) {
      health->SetServingStatus(false);  // every service, "" included
    }
    std::this_thread::sleep_for(shutdown.drain());
    (*listener)->Stop();
    server->Shutdown(std::chrono::system_clock::now() + shutdown.grace());
  });
  server->Wait();
  waiter.join();
  spdlog::info("stopped");
  return 0;
}
