#include "server/env/env_server.h"

#include "metrics/rpc_metrics_interceptor.h"
#include "rpc/parse_status_interceptor.h"
#include "server/env/env_metrics.h"
#include "rpc/server_security.h"

#include <malloc.h>

#include <algorithm>
#include <cmath>
#include <thread>
#include <vector>

#include <absl/synchronization/mutex.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/server_builder.h>
#include <spdlog/spdlog.h>

namespace aeropilot::env {

void ConfigureProcess() {
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  // 32 MiB is glibc's largest mmap threshold on 64-bit (DEFAULT_MMAP_THRESHOLD_MAX).
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 128 << 20);
  const int hw = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  mallopt(M_ARENA_MAX, std::max(4, 2 * hw));
}

absl::StatusOr<HostPort> ParseAddress(const std::string& address) {
  const auto bad = [&] {
    return absl::InvalidArgumentError("address: '" + address +
                                      "' is not HOST:PORT with a port in [0, 65535]");
  };
  const size_t colon = address.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 >= address.size()) return bad();
  const std::string h = address.substr(0, colon);
  const std::string p = address.substr(colon + 1);
  if (h.front() == '[' ? h.back() != ']' : h.find(':') != std::string::npos) return bad();
  if (p.size() > 5 || !std::all_of(p.begin(), p.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return bad();
  const int value = std::stoi(p);
  if (value > 65535) return bad();
  return HostPort{h, value};
}

absl::Status ValidateConfig(const EnvServerConfig& c) {
  if (absl::StatusOr<HostPort> address = ParseAddress(c.address);
      !address.ok() && !rpc::IsUnixSocketAddress(c.address)) {
    return address.status();
  }
  const auto bad = [](const char* message) { return absl::InvalidArgumentError(message); };
  if (c.threads < 0) return bad("threads: must be >= 0 (0: automatic)");
  const EnvLimits& l = c.limits;
  if (l.max_episodes < 1) return bad("max-episodes: must be >= 1");
  if (l.max_episodes > (1u << 30)) return bad("max-episodes: at most 2^30");
  if (l.max_episodes_per_session < 1) return bad("max-episodes-per-session: must be >= 1");
  if (l.max_batch < 1) return bad("max-batch: must be >= 1");
  if (!(l.idle_expiry_s > 0)) return bad("idle-expiry-s: must be > 0 (inf: never)");
  if (l.max_request_substeps < 1) return bad("max-request-substeps: must be >= 1");
  if (!(l.session_idle_timeout_s > 0)) return bad("session-idle-timeout-s: must be > 0 (inf: never)");
  if (!(l.session_reclaim_idle_s >= 0)) {
    return bad("session-reclaim-idle-s: must be >= 0 (inf: never)");
  }
  if (c.request_threads < 1) return bad("request-threads: must be >= 1");
  if (c.slice_substeps < 1) return bad("slice-substeps: must be >= 1");
  if (l.max_message_bytes < (64u << 10) || l.max_message_bytes > (1u << 31) - 1) {
    return bad("max-message-bytes: must be in [65536, 2147483647]");
  }
  return rpc::ValidateServerLimits(c.transport, l.max_message_bytes);
}

EnvServer::EnvServer(const EnvServerConfig& config) : config_(config) {}

EnvServer::~EnvServer() {
  if (server_ && !shut_down_) {
    Shutdown(std::chrono::milliseconds(0));
    Wait();
  }
  // Before the core goes: a scrape reads it.
  metrics_.reset();
}

absl::Status EnvServer::Start() {
  if (absl::Status valid = ValidateConfig(config_); !valid.ok()) return valid;
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials =
      rpc::MakeServerCredentials(config_.security, config_.address);
  if (!credentials.ok()) return credentials.status();

  if (!config_.metrics_address.empty()) {
    absl::StatusOr<std::unique_ptr<metrics::MetricsEndpoint>> endpoint =
        metrics::MetricsEndpoint::Start(config_.metrics_address);
    if (!endpoint.ok()) return endpoint.status();
    metrics_ = *std::move(endpoint);
  }
  core_ = std::make_unique<EnvCore>(config_);
  service_ = std::make_unique<EnvServiceImpl>(core_.get());

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  absl::StatusOr<std::unique_ptr<rpc::Listener>> listener =
      rpc::Listener::Bind(config_.address, config_.transport, *credentials, builder);
  if (!listener.ok()) return listener.status();
  listener_ = *std::move(listener);
  port_ = listener_->port();
  builder.RegisterService(service_.get());
  for (const ServiceFactory& make : service_factories_) {
    added_services_.push_back(make(core_.get()));
    builder.RegisterService(added_services_.back().get());
  }
  const int max_bytes = static_cast<int>(config_.limits.max_message_bytes);
  builder.SetMaxReceiveMessageSize(max_bytes);
  builder.SetMaxSendMessageSize(max_bytes);
  rpc::ApplyServerLimits(config_.transport, builder);
  admission_ = std::make_unique<rpc::CallAdmission>(config_.transport);
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(admission_->MakeInterceptorFactory());
  interceptors.push_back(rpc::MakeParseStatusInterceptorFactory());
  // Last: it records the status the interceptors before it left.
  if (metrics_) interceptors.push_back(metrics::MakeRpcMetricsInterceptorFactory(&metrics_->rpc()));
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  server_ = builder.BuildAndStart();
  if (!server_) {
    listener_.reset();
    return absl::UnavailableError("cannot start the gRPC server on " + config_.address);
  }
  listener_->Start();
  bound_address_ = listener_->address();
  if (metrics_) metrics_->Register(MakeEnvCoreMetrics(core_.get()));
  SetServing(true);
  return absl::OkStatus();
}

void EnvServer::SetServing(bool serving) {
  if (!server_) return;
  if (auto* health = server_->GetHealthCheckService()) {
    health->SetServingStatus(serving);  // every service, "" included
    health->SetServingStatus(v1::EnvService::service_full_name(), serving);
  }
}

void EnvServer::Shutdown(std::chrono::milliseconds grace) {
  if (!server_ || shut_down_) return;
  shut_down_ = true;
  SetServing(false);
  listener_->Stop();
  server_->Shutdown(std::chrono::system_clock::now() + grace);
}

void EnvServer::Wait() {
  if (server_) server_->Wait();
}

}  // namespace aeropilot::env
