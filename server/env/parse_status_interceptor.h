// gRPC's callback API (1.51, server_callback_handlers.h) answers a unary
// request whose bytes do not parse as the method's message with UNIMPLEMENTED
// and an empty message, before the service sees it. This server interceptor
// notes the failed parse (no message at POST_RECV_MESSAGE) and turns that
// status into INVALID_ARGUMENT naming the method. It is created for unary
// calls only (a Session stream gets none, so its messages pay nothing); on a
// unary call it costs no measurable time (docs/bad-input.md).
#pragma once

#include <memory>

#include <grpcpp/support/server_interceptor.h>

namespace aeropilot::env {

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
MakeParseStatusInterceptorFactory();

}  // namespace aeropilot::env
