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
  // The work of one Reset/Step: the sum over its items of the episode's
  // substeps (a Reset item counts kResetItemSubsteps). The default admits
  // every valid batch (max_batch x the largest substeps option).
  uint64_t max_request_substeps = 4096ull * 1000;
  // A Session stream that sends no message for this long is ended and its
  // episodes freed (inf: never).
  double session_idle_timeout_s = 300.0;
  // When a Reset finds the server full, streams idle at least this long are
  // ended (longest idle first) to make room (inf: never).
  double session_reclaim_idle_s = 30.0;
};

struct EnvServerConfig {
  std::string address = "127.0.0.1:50051";  // HOST:PORT; port 0 picks a free one
  int threads = 0;                          // stepping workers; 0: hardware threads - 1
  EnvLimits limits;
  std::string server_id;                    // reported by Stats; empty: host name
  // Scheduling (server/env/fair_scheduler.h): requests of at most this much
  // work (substeps) step on the calling thread; heavier ones run on runner
  // threads, in slices of at most slice_substeps handed out round-robin
  // across clients. At most request_threads heavy requests run at once.
  uint64_t inline_substeps = 2048;
  uint64_t slice_substeps = 16384;
  int request_threads = 16;
  // Interval of the idle-lease reaper; 0: min(idle_expiry_s / 4, 1 s).
  double reaper_interval_s = 0.0;
  // Connections, calls, unsent response bytes, idle / age / keepalive
  // (rpc/server_limits.h); keepalive finds vanished clients so their streams
  // (and episodes) are freed.
  rpc::ServerLimits transport;
  // TLS / mTLS / bearer token (docs/security.md); default plaintext, no token.
  rpc::ServerSecurityOptions security;
  // IP:PORT of the Prometheus /metrics endpoint (metrics/); empty: no metrics.
  std::string metrics_address;
};

// OK if the settings are usable, else INVALID_ARGUMENT "<flag>: <why>".
absl::Status ValidateConfig(const EnvServerConfig& config);

}  // namespace aeropilot::env
