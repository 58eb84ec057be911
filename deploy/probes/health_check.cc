#include "deploy/probes/health_check.h"

#include <grpcpp/grpcpp.h>

#include "grpc/health/v1/health.grpc.pb.h"

namespace aeropilot::deploy {

std::string ConnectionHint(const std::shared_ptr<grpc::Channel>& channel) {
  // A call that waited for the server and still has no READY connection
  // never got through the handshake (TRANSIENT_FAILURE, or still CONNECTING
  // when the deadline came).
  if (channel->GetState(false) == GRPC_CHANNEL_READY) return "";
  return " (no connection: server down or unreachable, or a TLS mismatch: plaintext client "
         "against a TLS server, server certificate not signed by --tls-ca, or issued for "
         "another name than the target / --tls-server-name)";
}

HealthResult CheckHealth(const std::shared_ptr<grpc::Channel>& channel, const std::string& service,
                         std::chrono::milliseconds timeout) {
  using grpc::health::v1::HealthCheckRequest;
  using grpc::health::v1::HealthCheckResponse;

  auto stub = grpc::health::v1::Health::NewStub(channel);

  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + timeout);
  // Without this a server that is still starting fails the probe at once;
  // with it the probe waits for the connection up to the deadline.
  context.set_wait_for_ready(true);

  HealthCheckRequest request;
  request.set_service(service);
  HealthCheckResponse response;
  const grpc::Status status = stub->Check(&context, request, &response);
  if (!status.ok()) {
    return {false, "rpc failed: code " + std::to_string(status.error_code()) + ": " +
                       status.error_message() + ConnectionHint(channel)};
  }
  if (response.status() != HealthCheckResponse::SERVING) {
    return {false, "status " + HealthCheckResponse::ServingStatus_Name(response.status())};
  }
  return {true, ""};
}

HealthResult CheckHealth(const std::string& target, const std::string& service,
                         std::chrono::milliseconds timeout,
                         const rpc::ClientSecurityOptions& security) {
  auto channel = rpc::CreateClientChannel(target, security, grpc::ChannelArguments());
  if (!channel.ok()) return {false, std::string(channel.status().message()), true};
  return CheckHealth(*channel, service, timeout);
}

}  // namespace aeropilot::deploy
