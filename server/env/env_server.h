// One running environment server: the gRPC server (EnvService, the standard
// grpc.health.v1 health service and server reflection) over an EnvCore.
// aeropilot-env-server's main, the tests and the benchmarks all start it
// through this class.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/server.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "metrics/metrics_endpoint.h"
#include "server/env/config.h"
#include "server/env/env_core.h"
#include "rpc/call_admission.h"
#include "rpc/listener.h"
#include "server/env/env_service.h"

namespace aeropilot::env {

// Process-wide tuning for the server, called once at start before any thread:
// - glibc malloc (mallopt): a fixed mmap threshold and a high trim threshold
//   keep megabyte request/response buffers in the heap instead of an
//   mmap/munmap (and page faults) per message, and a bounded arena count
//   keeps memory from fanning out over gRPC's threads;
// - abseil's mutex deadlock detection (on in Debian's build, ~2 % of a unary
//   call in gRPC's own locks) is turned off.
void ConfigureProcess();

struct HostPort {
  std::string host;
  int port = 0;
};

// Splits "HOST:PORT" (HOST may be a name, an IPv4 address or [IPv6]);
// INVALID_ARGUMENT "address: ..." if the form is wrong or the port is not in
// [0, 65535].
absl::StatusOr<HostPort> ParseAddress(const std::string& address);

class EnvServer {
 public:
  explicit EnvServer(const EnvServerConfig& config);
  ~EnvServer();  // shuts down (immediately) if still running
  EnvServer(const EnvServer&) = delete;
  EnvServer& operator=(const EnvServer&) = delete;

  // A further service on the same port over the same core (the dm_env_rpc
  // transport); made and registered by Start, so call this before it.
  using ServiceFactory = std::function<std::unique_ptr<grpc::Service>(EnvCore*)>;
  void AddService(ServiceFactory factory) { service_factories_.push_back(std::move(factory)); }

  // Binds and starts serving (and the metrics endpoint, if configured).
  // Errors: INVALID_ARGUMENT for settings that ValidateConfig refuses or
  // unusable TLS files, UNAVAILABLE if an address cannot be listened on.
  absl::Status Start();

  int port() const { return port_; }  // 0 on a unix: address
  // HOST:PORT with the port actually bound (e.g. "127.0.0.1:41377"), or
  // unix:PATH.
  const std::string& address() const { return bound_address_; }
  // IP:PORT of the /metrics endpoint with its bound port ("" without metrics).
  std::string metrics_address() const { return metrics_ ? metrics_->address() : ""; }

  // Health of "" and "aeropilot.v1.EnvService" (SERVING after Start).
  void SetServing(bool serving);
  // Health NOT_SERVING, then stops accepting calls and lets the running ones
  // (Session streams included) finish until the deadline; then cancels them.
  void Shutdown(std::chrono::milliseconds grace);
  void Wait();

  EnvCore& core() { return *core_; }

 private:
  EnvServerConfig config_;
  std::unique_ptr<metrics::MetricsEndpoint> metrics_;  // stopped first by ~EnvServer
  std::unique_ptr<EnvCore> core_;
  std::unique_ptr<EnvServiceImpl> service_;
  std::vector<ServiceFactory> service_factories_;
  std::vector<std::unique_ptr<grpc::Service>> added_services_;
  std::unique_ptr<rpc::CallAdmission> admission_;
  std::unique_ptr<rpc::Listener> listener_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  std::string bound_address_;
  bool shut_down_ = false;
};

}  // namespace aeropilot::env
