// One grpc.health.v1 Check call, the way container health checks and
// readiness waits need it: a bounded deadline and a yes/no answer with the
// reason when it is "no".
#pragma once

#include <chrono>
#include <string>

namespace aeropilot::deploy {

struct HealthResult {
  bool serving = false;
  // Empty when serving; else the gRPC error or the status the server reported.
  std::string detail;
};

// Asks the server at `target` (any gRPC target: "host:port", "dns:///name:port")
// whether `service` ("" for the whole server) is SERVING. Never throws; waits
// at most `timeout` including connection set-up.
HealthResult CheckHealth(const std::string& target, const std::string& service,
                         std::chrono::milliseconds timeout);

}  // namespace aeropilot::deploy
