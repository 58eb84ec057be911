// gRPC 1.51 answers a request whose bytes do not parse as the method's
// message before the service sees it: the callback API (env server, unary
// calls) with UNIMPLEMENTED, the sync API (eval server, server-streaming
// calls) with INTERNAL, both with an empty message. This server interceptor
// notes the failed parse (no message at POST_RECV_MESSAGE) and turns that
// status into INVALID_ARGUMENT naming the method. It is created for unary and
// server-streaming calls only (a bidirectional Session stream gets none, so
// its messages pay nothing); on a unary Step it costs no measurable time
// (docs/bad-input.md).
#pragma once

#include <memory>

#include <grpcpp/support/server_interceptor.h>

namespace aeropilot::rpc {

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
MakeParseStatusInterceptorFactory();

}  // namespace aeropilot::rpc
