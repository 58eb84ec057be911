#include "metrics/metrics_endpoint.h"

#include <algorithm>
#include <exception>

#include "metrics/rejections.h"

namespace aeropilot::metrics {

absl::StatusOr<std::unique_ptr<MetricsEndpoint>> MetricsEndpoint::Start(
    const std::string& address) {
  const size_t colon = address.rfind(':');
  const std::string host = colon == std::string::npos ? "" : address.substr(0, colon);
  const std::string port = colon == std::string::npos ? "" : address.substr(colon + 1);
  const bool ipv6 = host.size() > 2 && host.front() == '[' && host.back() == ']';
  const bool ipv4 = !host.empty() && std::all_of(host.begin(), host.end(), [](char c) {
    return (c >= '0' && c <= '9') || c == '.';
  });
  const bool port_ok = !port.empty() && port.size() <= 5 &&
                       std::all_of(port.begin(), port.end(),
                                   [](char c) { return c >= '0' && c <= '9'; }) &&
                       std::stoi(port) <= 65535;
  if (!(ipv4 || ipv6) || !port_ok) {
    return absl::InvalidArgumentError("metrics-address: '" + address +
                                      "' is not IPV4:PORT or [IPV6]:PORT with a port in "
                                      "[0, 65535] (an address, not a host name)");
  }

  std::unique_ptr<MetricsEndpoint> endpoint(new MetricsEndpoint());
  endpoint->registry_ = std::make_shared<prometheus::Registry>();
  endpoint->rpc_ = std::make_unique<RpcMetrics>(*endpoint->registry_);
  try {
    // Two HTTP threads: a scrape every few seconds needs no more.
    endpoint->exposer_ = std::make_unique<prometheus::Exposer>(address, 2);
  } catch (const std::exception& e) {
    return absl::UnavailableError("metrics-address: cannot listen on " + address + " (" +
                                  e.what() + ")");
  }
  const std::vector<int> ports = endpoint->exposer_->GetListeningPorts();
  if (ports.empty()) {
    return absl::UnavailableError("metrics-address: cannot listen on " + address);
  }
  endpoint->address_ = host + ":" + std::to_string(ports.front());
  endpoint->exposer_->RegisterCollectable(endpoint->registry_);
  InstallProcessRpcMetrics(endpoint->rpc_.get());
  return endpoint;
}

MetricsEndpoint::~MetricsEndpoint() {
  if (rpc_) UninstallProcessRpcMetrics(rpc_.get());
  exposer_.reset();  // no scrape runs past this point
}

void MetricsEndpoint::Register(std::shared_ptr<prometheus::Collectable> collectable) {
  collectables_.push_back(collectable);
  exposer_->RegisterCollectable(collectable);
}

}  // namespace aeropilot::metrics
