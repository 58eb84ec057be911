// Settings of one environment server (flags / config file of
// aeropilot-env-server; tests build them directly).
#pragma once

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "rpc/server_limits.h"
#include "rpc/server_security.h"

namespace aeropilot::env {

struct EnvLimits {
  uint32_t max_episodes = 16384;             // live episodes per server
  uint32_t max_episodes_per_session = 4096;  // live episodes per Session stream
  uint32_t max_batch = 4096;                 // items per Reset/Step/Close request
  double idle_expiry_s = 300.0;              // unary-Reset episodes idle this long are freed
  uint32_t max_message_bytes = 64u << 20;    // gRPC max receive and send message size
};

struct EnvServerConfig {
  std::string address = "127.0.0.1:50051";  // HOST:PORT; port 0 picks a free one
  int threads = 0;                          // stepping workers; 0: hardware threads - 1
  EnvLimits limits;
  std::string server_id;                    // reported by Stats; empty: host name
  // Batches of at most this many episodes step on the calling thread.
  uint32_t inline_batch = 32;
  // Interval of the idle-lease reaper; 0: min(idle_expiry_s / 4, 1 s).
  double reaper_interval_s = 0.0;
  // Connections, calls, unsent response bytes, idle / age / keepalive
  // (rpc/server_limits.h); keepalive finds vanished clients so their streams
  // (and episodes) are freed.
  rpc::ServerLimits transport;
  // TLS / mTLS / bearer token (docs/security.md); default plaintext, no token.
  rpc::ServerSecurityOptions security;
};

// OK if the settings are usable, else INVALID_ARGUMENT "<flag>: <why>".
absl::Status ValidateConfig(const EnvServerConfig& config);

}  // namespace aeropilot::env
