// The client half of server_security.h: a channel to an aeropilot server
// over plaintext or TLS (server verified against a CA, optionally presenting
// a client certificate for mTLS), with the bearer token on every call.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/channel.h>
#include <grpcpp/support/channel_arguments.h>

#include "absl/status/statusor.h"

namespace aeropilot::rpc {

struct ClientSecurityOptions {
  bool tls = false;             // TLS with the system roots (implied by tls_ca_file)
  std::string tls_ca_file;      // PEM CA bundle the server certificate must chain to
  std::string tls_cert_file;    // PEM client certificate (mTLS); needs tls_key_file
  std::string tls_key_file;     // PEM key of the client certificate
  std::string tls_server_name;  // expected name in the server certificate; empty: the target host
  std::string auth_token;       // bearer token given inline
  std::string auth_token_file;  // ... or read from a file

  bool uses_tls() const { return tls || !tls_ca_file.empty() || !tls_cert_file.empty(); }
};

// A channel to `target` with `args` (message sizes, keepalive, ...) plus the
// security settings. A bad setting fails with a message naming the flag:
// INVALID_ARGUMENT for half a key pair, a server name without TLS or a
// malformed token, ReadTextFile's error (NOT_FOUND, PERMISSION_DENIED, ...)
// for a file that cannot be read. Does not connect: a TLS or token mismatch
// shows up as the first call's status (UNAVAILABLE for a failed handshake,
// UNAUTHENTICATED for the token).
absl::StatusOr<std::shared_ptr<grpc::Channel>> CreateClientChannel(
    const std::string& target, const ClientSecurityOptions& options, grpc::ChannelArguments args);

}  // namespace aeropilot::rpc
