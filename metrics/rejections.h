// Process-wide entry points for counting what the gRPC interceptor cannot see,
// so that code deep in a service (which does not hold the server's
// RpcMetrics) can count without plumbing:
//
//  - CountRejectedInStream: one message of a stream answered with an error
//    while the stream goes on (the env Session stream's per-request errors).
//  - CountLimitHit: a configured limit refused something that is not
//    answered with a RESOURCE_EXHAUSTED status of a call or stream message
//    (those are counted already, with the limit their message names first):
//    e.g. a connection refused, or work shed inside a call that then succeeds.
//    `limit` is the flag that sets the limit ("max-connections").
//
// Both count into the RpcMetrics that the process's metrics endpoint
// installed (InstallProcessRpcMetrics), and do nothing when metrics are off
// (one atomic load).
#pragma once

#include <string_view>

#include <grpcpp/support/status.h>

#include "metrics/rpc_metrics.h"

namespace aeropilot::metrics {

// The last installed counts; `metrics` must stay valid until it is
// uninstalled (which does nothing if another has been installed since).
void InstallProcessRpcMetrics(RpcMetrics* metrics);
void UninstallProcessRpcMetrics(RpcMetrics* metrics);

// `path` is the stream's method path ("/aeropilot.v1.EnvService/Session").
void CountRejectedInStream(std::string_view path, grpc::StatusCode code,
                           std::string_view message);
void CountLimitHit(std::string_view limit);

}  // namespace aeropilot::metrics
