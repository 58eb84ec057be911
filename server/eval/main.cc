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

#include "metrics/metrics_endpoint.h"
#include "metrics/metrics_flags.h"
#include "metrics/rpc_metrics_interceptor.h"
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
  std::string metrics_address;
  // Evaluations are long sync-API calls, each with its own worker threads;
  // responses up to --max-message-mb must fit the unsent-bytes budget.
  aeropilot::rpc::ServerLimits transport;
  transport.max_calls = 256;
  transport.max_health_watches = 64;
  transport.max_unsent_bytes_per_connection = 256ull << 20;
  transport.max_unsent_bytes = 768ull << 20;
  app.add_option("--address", address, "HOST:PORT to listen on (port 0 picks a free port), or unix:PATH (a Unix "
                 "domain socket, removed on shutdown)")->capture_default_str();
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
  std::string checkpoint_dir;
  app.add_option("--checkpoint-dir", checkpoint_dir,
                 "let Policy.checkpoint_path read regular files inside DIR (and nowhere else; "
                 "no symbolic links followed)");
  app.add_flag_callback(
         "--allow-checkpoint-paths",
         [] {
           throw CLI::ValidationError("--allow-checkpoint-paths",
                                      "removed: use --checkpoint-dir DIR (paths are confined to "
                                      "it), or send the checkpoint bytes");
         })
      ->group("");
  int max_checkpoint_mb = static_cast<int>(opt.checkpoint_limits.max_bytes >> 20);
  app.add_option("--max-checkpoint-mb", max_checkpoint_mb,
                 "largest checkpoint, sent or read by path, and its tensor data [MiB]")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--max-checkpoint-layer-width", opt.checkpoint_limits.max_layer_width,
                 "widest layer of a checkpoint's actor")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 20))
      ->capture_default_str();
  app.add_option("--max-checkpoint-parameters", opt.checkpoint_limits.max_parameters,
                 "weights plus biases of a checkpoint's actor")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 30))
      ->capture_default_str();
  app.add_option("--max-episode-substeps", opt.request_limits.max_episode_substeps,
                 "max_steps x substeps of one episode")
      ->check(CLI::Range(uint64_t{2}, uint64_t{100'000'000}))
      ->capture_default_str();
  app.add_option("--max-request-substeps", opt.request_limits.max_request_substeps,
                 "max_steps x substeps summed over one request's episodes")
      ->check(CLI::Range(uint64_t{2}, uint64_t{1'000'000'000'000}))
      ->capture_default_str();
  int max_trajectory_mb = static_cast<int>(opt.request_limits.max_trajectory_bytes >> 20);
  app.add_option("--max-trajectory-mb", max_trajectory_mb,
                 "recorded trajectories of one reply, estimated before the work [MiB]; at most "
                 "--max-message-mb")
      ->check(CLI::Range(1, 2047))
      ->capture_default_str();
  aeropilot::metrics::AddMetricsFlags(app, &metrics_address);
  aeropilot::rpc::AddShutdownFlags(app, &shutdown);
  aeropilot::rpc::AddServerSecurityFlags(app, &security);
  aeropilot::rpc::AddServerLimitFlags(app, &transport);
  CLI11_PARSE(app, argc, argv);
  if (max_trajectory_mb > max_message_mb) {
    spdlog::error("--max-trajectory-mb: {} exceeds --max-message-mb {} (such a reply could not "
                  "be sent)",
                  max_trajectory_mb, max_message_mb);
    return 2;
  }
  opt.checkpoint_limits.max_bytes = uint64_t(max_checkpoint_mb) << 20;
  opt.checkpoint_limits.max_decoded_bytes = opt.checkpoint_limits.max_bytes;
  opt.request_limits.max_trajectory_bytes = uint64_t(max_trajectory_mb) << 20;
  if (!checkpoint_dir.empty()) {
    auto dir = aeropilot::eval::CheckpointDirectory::Open(checkpoint_dir);
    if (!dir.ok()) {
      spdlog::error("{}", std::string(dir.status().message()));
      return 2;
    }
    opt.checkpoint_dir = *std::move(dir);
  }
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

  std::unique_ptr<aeropilot::metrics::MetricsEndpoint> metrics;
  if (!metrics_address.empty()) {
    auto endpoint = aeropilot::metrics::MetricsEndpoint::Start(metrics_address);
    if (!endpoint.ok()) {
      spdlog::error("{}", std::string(endpoint.status().message()));
      return 2;
    }
    metrics = *std::move(endpoint);
  }

  aeropilot::eval::EvalServiceImpl service(opt);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  auto listener = aeropilot::rpc::Listener::Bind(address, transport, *creds, builder);
  if (!listener.ok()) {
    spdlog::error("--address: {}", std::string(listener.status().message()));
    return 1;
  }
  builder.SetMaxSendMessageSize(max_message_mb * 1024 * 1024);
  builder.RegisterService(&service);
  aeropilot::rpc::ApplyServerLimits(transport, builder);
  aeropilot::rpc::CallAdmission admission(transport);
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(admission.MakeInterceptorFactory());
  interceptors.push_back(aeropilot::rpc::MakeParseStatusInterceptorFactory());
  // Last: it records the status the interceptors before it left.
  if (metrics) {
    interceptors.push_back(aeropilot::metrics::MakeRpcMetricsInterceptorFactory(&metrics->rpc()));
  }
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server) {
    spdlog::error("--address: cannot start the gRPC server on {}", address);
    return 1;
  }
  (*listener)->Start();
  // "listening on HOST:PORT" with the bound port, or "listening on unix:PATH"
  // (scripts and tests parse it).
  spdlog::info("aeropilot-eval-server listening on {}, {}, baseline {}", (*listener)->address(),
               aeropilot::rpc::DescribeServerSecurity(security), baseline_table);
  // The limits in force (docs/limits.md), so an operator reads them from the log.
  const auto& cl = opt.checkpoint_limits;
  const auto& rl = opt.request_limits;
  spdlog::info("limits: checkpoint {} bytes, layer width {}, {} parameters; {} substeps per "
               "episode, {} per request; trajectories {} bytes; {} episodes, {} with "
               "trajectories per request; checkpoint paths {}",
               cl.max_bytes, cl.max_layer_width, cl.max_parameters, rl.max_episode_substeps,
               rl.max_request_substeps, rl.max_trajectory_bytes, opt.max_episodes,
               opt.max_trajectories,
               opt.checkpoint_dir ? "under " + opt.checkpoint_dir->path() : std::string("off"));
  if (metrics) spdlog::info("metrics on http://{}/metrics", metrics->address());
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
