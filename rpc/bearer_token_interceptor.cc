#include "rpc/bearer_token_interceptor.h"

#include <utility>

#include <grpcpp/support/interceptor.h>

#include "rpc/bearer_token.h"

namespace aeropilot::rpc {
namespace {

class BearerTokenInterceptor : public grpc::experimental::Interceptor {
 public:
  explicit BearerTokenInterceptor(std::string header_value)
      : header_value_(std::move(header_value)) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    using grpc::experimental::InterceptionHookPoints;
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_INITIAL_METADATA)) {
      methods->GetSendInitialMetadata()->insert(
          std::make_pair(std::string(kAuthorizationHeader), header_value_));
    }
    methods->Proceed();
  }

 private:
  const std::string header_value_;
};

}  // namespace

BearerTokenInterceptorFactory::BearerTokenInterceptorFactory(std::string token)
    : header_value_(BearerHeaderValue(token)) {}

grpc::experimental::Interceptor* BearerTokenInterceptorFactory::CreateClientInterceptor(
    grpc::experimental::ClientRpcInfo* /*info*/) {
  return new BearerTokenInterceptor(header_value_);
}

}  // namespace aeropilot::rpc
