// The transport limits of a server (env and eval alike): how many connections
// and concurrent calls it holds, how many response bytes it keeps for clients
// that do not read them, and when idle or silent connections are closed.
// Every bound has a default that keeps a server inside its pod's memory
// (deploy/k8s: 1 GiB env, 2 GiB eval); docs/limits.md "Transport" lists them.
//
//   connections       Listener (rpc/listener.h): at most max_connections, and
//                     never more than RLIMIT_NOFILE minus fd_reserve, so
//                     accept() never meets EMFILE (gRPC 1.51's listener stops
//                     for good after one); the rest are accepted and closed
//   calls             CallAdmission (rpc/call_admission.h): max_calls live
//                     calls per server, max_health_watches of them
//                     grpc.health.v1.Health/Watch; RESOURCE_EXHAUSTED beyond
//   streams           max_streams_per_connection (HTTP/2 SETTINGS): a client
//                     opening more waits for one to end
//   unsent bytes      CallAdmission: responses handed to gRPC but not yet
//                     written to the client (serialized bytes plus the
//                     message they came from), per connection and per server;
//                     a response past either bound is not sent and its call
//                     ends RESOURCE_EXHAUSTED
//   idle / age        gRPC's max_connection_idle / max_connection_age (GOAWAY,
//                     then close), keepalive pings with a timeout
#pragma once

#include <cstdint>
#include <string>

#include <CLI/App.hpp>
#include <grpcpp/server_builder.h>

#include "absl/status/status.h"

namespace aeropilot::rpc {

struct ServerLimits {
  uint32_t max_connections = 1024;            // open client connections
  uint32_t fd_reserve = 64;                   // file descriptors kept free of connections
  uint32_t max_streams_per_connection = 128;  // HTTP/2 SETTINGS_MAX_CONCURRENT_STREAMS
  uint32_t max_calls = 2048;                  // live calls (streams) per server
  uint32_t max_health_watches = 128;          // of which grpc.health.v1.Health/Watch
  // Unsent responses, counted as their serialized bytes plus the message
  // they were built from (rpc/call_admission.h).
  uint64_t max_unsent_bytes_per_connection = 128ull << 20;
  uint64_t max_unsent_bytes = 256ull << 20;   // all connections together
  double max_connection_idle_s = 300;         // no call for this long: closed (inf: never)
  double max_connection_age_s = 0;            // any connection this old: closed (0: never)
  double max_connection_age_grace_s = 30;     // calls' time to finish after the age GOAWAY
  double keepalive_time_s = 30;               // ping a connection silent this long
  double keepalive_timeout_s = 10;            // ... and close it if the ping is not answered
  double handshake_timeout_s = 10;            // TLS handshake / HTTP/2 preface
  uint32_t max_threads = 0;                   // sync-API server threads (0: max_calls + 16)
};

// INVALID_ARGUMENT "--<flag>: <why>" for a setting that cannot work
// (e.g. a budget of unsent bytes smaller than one message of
// `max_message_bytes`, which could then never be sent).
absl::Status ValidateServerLimits(const ServerLimits& limits, uint64_t max_message_bytes);

// The flags of every field above (--max-connections, --fd-reserve, ...) in an
// option group "Transport limits", with their defaults shown.
void AddServerLimitFlags(CLI::App& app, ServerLimits* limits);

// The channel arguments and the resource quota (threads) of `limits` on
// `builder`. Connections and calls are bounded by the Listener and the
// CallAdmission interceptor, which the server adds itself.
void ApplyServerLimits(const ServerLimits& limits, grpc::ServerBuilder& builder);

// One line for the start-up log ("1024 connections, 2048 calls (128
// health watches), ...").
std::string DescribeServerLimits(const ServerLimits& limits);

}  // namespace aeropilot::rpc
