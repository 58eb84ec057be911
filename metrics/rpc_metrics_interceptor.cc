#include "metrics/rpc_metrics_interceptor.h"

#include <chrono>

#include <grpcpp/server_context.h>

namespace aeropilot::metrics {
namespace {

using grpc::experimental::InterceptionHookPoints;
using Clock = std::chrono::steady_clock;

class RpcMetricsInterceptor final : public grpc::experimental::Interceptor {
 public:
  RpcMetricsInterceptor(RpcMetrics::Method* method, grpc::ServerContextBase* context)
      : method_(method), context_(context), start_(Clock::now()) {
    method_->Started();
  }
  ~RpcMetricsInterceptor() override {
    if (!finished_) Finish(grpc::StatusCode::CANCELLED, "");
  }

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS)) {
      // A stream whose client went away is usually finished OK by its
      // reactor (its reads ended); that status reaches no one.
      if (context_ != nullptr && context_->IsCancelled()) {
        Finish(grpc::StatusCode::CANCELLED, "");
      } else {
        const grpc::Status status = methods->GetSendStatus();
        Finish(status.error_code(), status.error_message());
      }
    }
    methods->Proceed();
  }

 private:
  void Finish(grpc::StatusCode code, std::string_view message) {
    finished_ = true;
    method_->Finished(code, message, std::chrono::duration<double>(Clock::now() - start_).count());
  }

  RpcMetrics::Method* const method_;
  grpc::ServerContextBase* const context_;
  const Clock::time_point start_;
  bool finished_ = false;
};

class RpcMetricsInterceptorFactory final
    : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit RpcMetricsInterceptorFactory(RpcMetrics* metrics) : metrics_(metrics) {}

  grpc::experimental::Interceptor* CreateServerInterceptor(
      grpc::experimental::ServerRpcInfo* info) override {
    const char* path = info->method();
    return new RpcMetricsInterceptor(&metrics_->ForPath(path != nullptr ? path : ""),
                                     info->server_context());
  }

 private:
  RpcMetrics* const metrics_;
};

}  // namespace

std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>
MakeRpcMetricsInterceptorFactory(RpcMetrics* metrics) {
  return std::make_unique<RpcMetricsInterceptorFactory>(metrics);
}

}  // namespace aeropilot::metrics
