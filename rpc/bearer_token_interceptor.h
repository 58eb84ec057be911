// Client-side: adds "authorization: Bearer <token>" to every call made on a
// channel. An interceptor rather than gRPC call credentials because call
// credentials are refused on plaintext channels, and a token-protected
// loopback server is plaintext.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/support/client_interceptor.h>

namespace aeropilot::rpc {

class BearerTokenInterceptorFactory
    : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit BearerTokenInterceptorFactory(std::string token);
  grpc::experimental::Interceptor* CreateClientInterceptor(
      grpc::experimental::ClientRpcInfo* info) override;

 private:
  const std::string header_value_;  // "Bearer <token>"
};

}  // namespace aeropilot::rpc
