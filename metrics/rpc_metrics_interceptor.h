// A gRPC server interceptor that counts and times every call in RpcMetrics:
// the call starts when gRPC creates the interceptor (before its request is
// read), ends at the status it sends (as other interceptors left it: register
// this factory after any that modify the status, e.g. the parse-status
// interceptor). A call the client cancelled counts as CANCELLED whatever
// the server answered (no one receives it), also when no status is sent
// (then it ends when gRPC destroys the call). For sync and callback services
// only (it asks ServerContext::IsCancelled at the status, which the async
// API allows only after its done tag; no server here uses that API). Every call type
// is intercepted, streams included: a stream pays one hook per message batch
// (no lock, no clock), and its start and end like a unary call.
#pragma once

#include <memory>

#include <grpcpp/support/server_interceptor.h>

#include "metrics/rpc_metrics.h"

namespace aeropilot::metrics {

// `metrics` must outlive the server the factory is given to.
std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
MakeRpcMetricsInterceptorFactory(RpcMetrics* metrics);

}  // namespace aeropilot::metrics
