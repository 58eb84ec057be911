// One grpc.health.v1 Check call, the way container health checks and
// readiness waits need it: a bounded deadline and a yes/no answer with the
// reason when it is "no".
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include <grpcpp/channel.h>

#include "rpc/client_security.h"

namespace aeropilot::deploy {

struct HealthResult {
  bool serving = false;
  // Empty when serving; else the gRPC error or the status the server reported.
  std::string detail;
  // True when no call was made because the security settings are bad
  // (unreadable CA, half a key pair, malformed token): `detail` names the flag.
  bool bad_settings = false;
};

// Asks the server at `target` (any gRPC target: "host:port", "dns:///name:port")
// whether `service` ("" for the whole server) is SERVING, over a channel made
// by rpc::CreateClientChannel from `security` (default: plaintext, no
// token). The servers leave health open, so no token is needed, but a TLS
// server needs --tls-ca (or --tls). Never throws; waits at most `timeout`
// including connection set-up.
HealthResult CheckHealth(const std::string& target, const std::string& service,
                         std::chrono::milliseconds timeout,
                         const rpc::ClientSecurityOptions& security = {});

// The same over an existing channel.
HealthResult CheckHealth(const std::shared_ptr<grpc::Channel>& channel, const std::string& service,
                         std::chrono::milliseconds timeout);

// After a failed call on `channel`: a hint when the channel could not connect
// at all (not READY: TRANSIENT_FAILURE or still CONNECTING), which is what a TLS mismatch looks like to a
// client that waits for the server (plaintext against TLS, an untrusted CA, a
// certificate for another name). Empty when the channel is connected.
std::string ConnectionHint(const std::shared_ptr<grpc::Channel>& channel);

}  // namespace aeropilot::deploy
