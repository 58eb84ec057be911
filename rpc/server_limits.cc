#include "rpc/server_limits.h"

#include <cmath>
#include <limits>

#include <CLI/CLI.hpp>
#include <grpcpp/resource_quota.h>

#include "absl/strings/str_format.h"

namespace aeropilot::rpc {
namespace {

// Seconds -> a channel argument in milliseconds; `forever` for inf (and 0
// where 0 means "never").
int Millis(double seconds, bool zero_is_never = false) {
  if (!std::isfinite(seconds) || (zero_is_never && seconds == 0)) {
    return std::numeric_limits<int>::max();  // gRPC's "infinite" for these arguments
  }
  return static_cast<int>(std::llround(seconds * 1000));
}

std::string Seconds(double s, const char* never) {
  return !std::isfinite(s) || s == 0 ? std::string(never) : absl::StrFormat("%g s", s);
}

}  // namespace

absl::Status ValidateServerLimits(const ServerLimits& l, uint64_t max_message_bytes) {
  const auto bad = [](const std::string& m) { return absl::InvalidArgumentError(m); };
  if (l.max_connections < 1) return bad("--max-connections: must be >= 1");
  if (l.max_streams_per_connection < 1) return bad("--max-streams-per-connection: must be >= 1");
  if (l.max_calls < 1) return bad("--max-calls: must be >= 1");
  if (l.max_health_watches > l.max_calls) {
    return bad("--max-health-watches: must be <= --max-calls (" + std::to_string(l.max_calls) +
               ")");
  }
  if (l.max_unsent_bytes_per_connection < max_message_bytes) {
    return bad(absl::StrFormat(
        "--max-unsent-bytes-per-connection: %d is below the largest message (%d bytes), which "
        "could then never be sent",
        l.max_unsent_bytes_per_connection, max_message_bytes));
  }
  if (l.max_unsent_bytes < l.max_unsent_bytes_per_connection) {
    return bad("--max-unsent-bytes: must be >= --max-unsent-bytes-per-connection");
  }
  if (!(l.max_connection_idle_s > 0)) {
    return bad("--max-connection-idle-s: must be > 0 (inf: never)");
  }
  if (!(l.max_connection_age_s >= 0)) return bad("--max-connection-age-s: must be >= 0 (0: never)");
  if (!(l.max_connection_age_grace_s >= 0)) return bad("--max-connection-age-grace-s: must be >= 0");
  if (!(l.keepalive_time_s >= 1)) return bad("--keepalive-time-s: must be >= 1");
  if (!(l.keepalive_timeout_s >= 1)) return bad("--keepalive-timeout-s: must be >= 1");
  if (!(l.handshake_timeout_s >= 1)) return bad("--handshake-timeout-s: must be >= 1");
  // Seconds beyond ~24 days do not fit the milliseconds of a channel argument.
  for (double s : {l.max_connection_idle_s, l.max_connection_age_s, l.max_connection_age_grace_s,
                   l.keepalive_time_s, l.keepalive_timeout_s, l.handshake_timeout_s}) {
    if (std::isfinite(s) && s > 2e6) return bad("transport limits: durations are at most 2e6 s");
  }
  return absl::OkStatus();
}

void AddServerLimitFlags(CLI::App& app, ServerLimits* l) {
  CLI::App* g = app.add_option_group(
      "Transport limits", "Connections, calls, unsent bytes and connection lifetimes "
                          "(docs/limits.md, Transport)");
  g->add_option("--max-connections", l->max_connections,
                "Open client connections; more are accepted and closed at once (also kept "
                "below RLIMIT_NOFILE - --fd-reserve)")
      ->capture_default_str();
  g->add_option("--fd-reserve", l->fd_reserve,
                "File descriptors never used by connections (files, gRPC itself)")
      ->capture_default_str();
  g->add_option("--max-streams-per-connection", l->max_streams_per_connection,
                "Concurrent calls (HTTP/2 streams) one connection may have open")
      ->capture_default_str();
  g->add_option("--max-calls", l->max_calls,
                "Live calls (streams included) per server; more end RESOURCE_EXHAUSTED")
      ->capture_default_str();
  g->add_option("--max-health-watches", l->max_health_watches,
                "Of --max-calls, grpc.health.v1.Health/Watch streams (open without a token)")
      ->capture_default_str();
  g->add_option("--max-unsent-bytes-per-connection", l->max_unsent_bytes_per_connection,
                "Response bytes waiting for one client to read them; a response past it ends "
                "RESOURCE_EXHAUSTED")
      ->capture_default_str();
  g->add_option("--max-unsent-bytes", l->max_unsent_bytes,
                "Response bytes waiting for clients to read them, all connections together")
      ->capture_default_str();
  g->add_option("--max-connection-idle-s", l->max_connection_idle_s,
                "A connection without calls this long is closed (inf: never)")
      ->capture_default_str();
  g->add_option("--max-connection-age-s", l->max_connection_age_s,
                "Any connection this old is closed after --max-connection-age-grace-s (0: never)")
      ->capture_default_str();
  g->add_option("--max-connection-age-grace-s", l->max_connection_age_grace_s,
                "Time the calls of an aged connection get to finish")
      ->capture_default_str();
  g->add_option("--keepalive-time-s", l->keepalive_time_s,
                "Ping a connection that was silent this long")
      ->capture_default_str();
  g->add_option("--keepalive-timeout-s", l->keepalive_timeout_s,
                "Close a connection whose ping is unanswered this long")
      ->capture_default_str();
  g->add_option("--handshake-timeout-s", l->handshake_timeout_s,
                "Close a connection whose TLS handshake has not finished in this time")
      ->capture_default_str();
  g->add_option("--max-threads", l->max_threads,
                "Threads gRPC may start for sync-API calls (0: --max-calls + 16)")
      ->capture_default_str();
}

void ApplyServerLimits(const ServerLimits& l, grpc::ServerBuilder& builder) {
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS,
                             static_cast<int>(l.max_streams_per_connection));
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS, Millis(l.max_connection_idle_s));
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_MS, Millis(l.max_connection_age_s, true));
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS,
                             Millis(l.max_connection_age_grace_s));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, Millis(l.keepalive_time_s));
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, Millis(l.keepalive_timeout_s));
  // Pings keep going on connections without calls, so a vanished client's
  // connection is found and closed even when it holds no stream.
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  // Clients may ping (their own keepalive) every 10 s without being cut off.
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
  builder.AddChannelArgument(GRPC_ARG_SERVER_HANDSHAKE_TIMEOUT_MS, Millis(l.handshake_timeout_s));
  grpc::ResourceQuota quota("aeropilot-server");
  quota.SetMaxThreads(static_cast<int>(l.max_threads != 0 ? l.max_threads : l.max_calls + 16));
  builder.SetResourceQuota(quota);
}

std::string DescribeServerLimits(const ServerLimits& l) {
  return absl::StrFormat(
      "%d connections (fd reserve %d), %d streams per connection, %d calls (%d health "
      "watches), unsent bytes %d MiB per connection / %d MiB, idle close %s, age close %s, "
      "keepalive %g s + %g s",
      l.max_connections, l.fd_reserve, l.max_streams_per_connection, l.max_calls,
      l.max_health_watches, l.max_unsent_bytes_per_connection >> 20, l.max_unsent_bytes >> 20,
      Seconds(l.max_connection_idle_s, "never"), Seconds(l.max_connection_age_s, "never"),
      l.keepalive_time_s, l.keepalive_timeout_s);
}

}  // namespace aeropilot::rpc
