// A server process's Prometheus endpoint: an HTTP server (prometheus-cpp's
// Exposer, civetweb) that answers GET /metrics with the text exposition
// format of its registry, which holds the process's RpcMetrics (installed
// process-wide for metrics/rejections.h) and any collectables registered.
// One per process; destroying it stops the HTTP server and uninstalls the
// RpcMetrics.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <prometheus/collectable.h>
#include <prometheus/exposer.h>
#include <prometheus/registry.h>

#include "absl/status/statusor.h"
#include "metrics/rpc_metrics.h"

namespace aeropilot::metrics {

class MetricsEndpoint {
 public:
  // Serves on `address`: "IPV4:PORT" or "[IPV6]:PORT" (an address, not a
  // name; port 0 picks a free one). INVALID_ARGUMENT "metrics-address: ..."
  // if the form is wrong, UNAVAILABLE if it cannot be listened on.
  static absl::StatusOr<std::unique_ptr<MetricsEndpoint>> Start(const std::string& address);
  ~MetricsEndpoint();
  MetricsEndpoint(const MetricsEndpoint&) = delete;
  MetricsEndpoint& operator=(const MetricsEndpoint&) = delete;

  RpcMetrics& rpc() { return *rpc_; }
  // Exposes `collectable` too, kept alive by this endpoint.
  void Register(std::shared_ptr<prometheus::Collectable> collectable);
  // HOST:PORT with the port actually bound; scraped at http://HOST:PORT/metrics.
  const std::string& address() const { return address_; }

 private:
  MetricsEndpoint() = default;

  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<RpcMetrics> rpc_;
  std::vector<std::shared_ptr<prometheus::Collectable>> collectables_;
  std::unique_ptr<prometheus::Exposer> exposer_;  // last: stops first
  std::string address_;
};

}  // namespace aeropilot::metrics
