#include "rpc/parse_status_interceptor.h"

#include <string>

#include <grpcpp/support/status.h>

namespace aeropilot::rpc {
namespace {

using grpc::experimental::InterceptionHookPoints;

class ParseStatusInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit ParseStatusInterceptor(const char* method) : method_(method) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_MESSAGE) &&
        methods->GetRecvMessage() == nullptr) {
      unparsed_ = true;
    }
    if (unparsed_ &&
        methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS)) {
      methods->ModifySendStatus(grpc::Status(
          grpc::StatusCode::INVALID_ARGUMENT,
          std::string("request: missing, or its bytes do not parse as the request message of ") +
              (method_ != nullptr ? method_ : "this method")));
    }
    methods->Proceed();
  }

 private:
  const char* method_;
  bool unparsed_ = false;
};

class ParseStatusInterceptorFactory final
    : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    using Type = grpc::experimental::ServerRpcInfo::Type;
    if (info->type() != Type::UNARY && info->type() != Type::SERVER_STREAMING) return nullptr;
    return new ParseStatusInterceptor(info->method());
  }
};

}  // namespace

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
MakeParseStatusInterceptorFactory() {
  return std::make_unique<ParseStatusInterceptorFactory>();
}

}  // namespace aeropilot::rpc
