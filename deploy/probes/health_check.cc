#include "deploy/probes/health_check.h"

#include <grpcpp/grpcpp.h>

#include "grpc/health/v1/health.grpc.pb.h"

namespace aeropilot::deploy {

HealthResult CheckHealth(const std::string& target, const std::string& service,
                         std::chrono::milliseconds timeout) {
  using grpc::health::v1::HealthCheckRequest;
  using grpc::health::v1::HealthCheckResponse;

  auto channel = grpc::CreateChannel(target, grpc::InsecureChannelCredentials());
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
                       status.error_message()};
  }
  if (response.status() != HealthCheckResponse::SERVING) {
    return {false, "status " + HealthCheckResponse::ServingStatus_Name(response.status())};
  }
  return {true, ""};
}

}  // namespace aeropilot::deploy
