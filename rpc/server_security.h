// How a server is reached safely: TLS from a certificate and key, optional
// mTLS (client certificates required and verified against a CA), and an
// optional bearer token checked on every call except the health probes.
//
//   none set                 plaintext (keep it on loopback: the default)
//   --tls-cert + --tls-key   TLS
//   + --tls-client-ca        mTLS: clients without a certificate signed by
//                            that CA fail the handshake
//   --auth-token[-file]      every RPC but grpc.health.v1 needs
//                            "authorization: Bearer <token>", else
//                            UNAUTHENTICATED. Without TLS the token would be
//                            readable on the wire, so it is then only allowed
//                            on a loopback address and only loopback peers
//                            are accepted (gRPC local credentials).
//
// Exposure: plaintext without a token on an address reachable from other
// hosts (0.0.0.0, [::], a LAN address) lets anyone who can reach it run and
// read episodes; it is refused unless --insecure-public says that is meant
// (then ExposureWarning names it for a loud start-up log line). TLS without
// client certificates or a token is allowed, with the same kind of warning.
#pragma once

#include <memory>
#include <set>
#include <string>

#include <grpcpp/security/server_credentials.h>

#include "absl/status/statusor.h"
#include "rpc/bearer_token_processor.h"

namespace aeropilot::rpc {

struct ServerSecurityOptions {
  std::string tls_cert_file;       // PEM certificate chain of the server
  std::string tls_key_file;        // PEM private key of that certificate
  std::string tls_client_ca_file;  // PEM CA bundle; set: client certificates required
  std::string auth_token;          // shared secret given inline (visible in `ps`)
  std::string auth_token_file;     // ... or read from a file (first line, trimmed)
  bool insecure_public = false;    // allow plaintext without a token beyond loopback
  // Methods callable without the token.
  std::set<std::string> open_methods = HealthMethods();

  bool tls() const { return !tls_cert_file.empty(); }
};

// Credentials for ServerBuilder::AddListeningPort at `address` ("HOST:PORT"
// or "unix:PATH"). Reads and checks every file and the token. A bad setting
// fails with a message naming the flag ("--tls-key: ..."): INVALID_ARGUMENT
// for half a key pair, a client CA without TLS, a file that is not PEM, a
// malformed token, a token without TLS off loopback, or plaintext without a
// token off loopback without --insecure-public; ReadTextFile's error
// (NOT_FOUND, PERMISSION_DENIED, ...) for a file that cannot be read.
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(
    const ServerSecurityOptions& options, const std::string& address);

// One line for the start-up log, e.g. "TLS with client certificates, bearer
// token"; never includes the secret.
std::string DescribeServerSecurity(const ServerSecurityOptions& options);

// Empty when `address` is loopback or access needs a token or a client
// certificate; else a warning naming who can reach the server and what they
// can do, for the start-up log (servers log it at warning level).
std::string ExposureWarning(const ServerSecurityOptions& options, const std::string& address);

// True for "127.x.x.x", "localhost", "[::1]" / "::1" hosts and "unix:" paths.
bool IsLoopbackAddress(const std::string& address);

}  // namespace aeropilot::rpc
