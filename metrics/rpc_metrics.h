// The gRPC metrics of one server process, in a prometheus::Registry:
//
//   aeropilot_rpc_requests_total{service,method,code}           counter
//   aeropilot_rpc_request_duration_seconds{service,method,code} histogram
//   aeropilot_rpc_requests_in_flight{service,method}            gauge
//   aeropilot_rpc_rejected_requests_total{service,method,code,limit} counter
//   aeropilot_limit_rejections_total{limit}                     counter
//
// `service` and `method` come from the call's path ("/aeropilot.v1.EnvService/
// Step" -> "aeropilot.v1.EnvService", "Step"), `code` is the gRPC status name
// ("OK", "INVALID_ARGUMENT", ...). A call is one request: a unary call, or a
// whole stream (its duration is the stream's life). A rejected request is a
// call that ends with a status other than OK and CANCELLED (a call its
// client gave up was not refused), or one message of a stream
// answered with an error while the stream goes on (CountRejected); `limit` is
// LimitNamedBy(message) for RESOURCE_EXHAUSTED and "" otherwise. Every
// RESOURCE_EXHAUSTED rejection is also a limit hit; CountLimitHit counts a hit
// that answers no request with that status. docs/operations.md lists them
// with their meaning.
//
// Thread-safe. The per-call path (Method::Started / Finished) takes no lock
// once a (method, code) pair has been seen: an atomic gauge, a counter and a
// histogram observation (prometheus-cpp's own short mutex per series).
#pragma once

#include <array>
#include <atomic>
#include <memory>
#include <string>
#include <string_view>

#include <absl/container/flat_hash_map.h>
#include <absl/synchronization/mutex.h>
#include <grpcpp/support/status.h>
#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

namespace aeropilot::metrics {

// Upper bounds of the duration histogram [s]: a unary Step of one episode
// takes ~0.1 ms on loopback, a large Evaluate minutes; a Session stream's
// life usually falls in +Inf.
const prometheus::Histogram::BucketBoundaries& RequestDurationBuckets();

// "OK", "CANCELLED", ... (gRPC's names); "UNKNOWN" for a number outside them.
const char* StatusCodeName(grpc::StatusCode code);

class RpcMetrics {
 public:
  // Adds the families above to `registry`, which must outlive this object.
  explicit RpcMetrics(prometheus::Registry& registry);
  RpcMetrics(const RpcMetrics&) = delete;
  RpcMetrics& operator=(const RpcMetrics&) = delete;

  class Method;
  // The series of the method at `path` ("/package.Service/Method"; a path of
  // another form is its own service with method ""). Made on first use and
  // kept for the life of this object; past 256 paths, further ones share
  // service "other", method "other".
  Method& ForPath(std::string_view path);

  // One rejected request that does not end its call (see above).
  void CountRejected(Method& method, grpc::StatusCode code, std::string_view message);
  // One limit hit: `limit` names it (a flag or field, e.g. "max-episodes").
  void CountLimitHit(std::string_view limit);

  class Method {
   public:
    void Started() { in_flight_->Increment(); }
    // The call ended with `code` (and `message`) after `seconds`.
    void Finished(grpc::StatusCode code, std::string_view message, double seconds);

   private:
    friend class RpcMetrics;
    struct Series {
      prometheus::Counter* requests;
      prometheus::Histogram* duration;
    };
    Method(RpcMetrics* owner, std::string service, std::string method);
    Series& SeriesFor(grpc::StatusCode code);

    RpcMetrics* const owner_;
    const std::string service_;
    const std::string method_;
    prometheus::Gauge* in_flight_;
    static constexpr int kCodes = 17;  // OK .. UNAUTHENTICATED
    std::array<std::atomic<Series*>, kCodes> series_{};
    std::array<std::unique_ptr<Series>, kCodes> owned_series_;
  };

 private:
  prometheus::Family<prometheus::Counter>& requests_;
  prometheus::Family<prometheus::Histogram>& duration_;
  prometheus::Family<prometheus::Gauge>& in_flight_;
  prometheus::Family<prometheus::Counter>& rejected_;
  prometheus::Family<prometheus::Counter>& limit_hits_;

  absl::Mutex mu_;
  absl::flat_hash_map<std::string, std::unique_ptr<Method>> methods_ ABSL_GUARDED_BY(mu_);
};

}  // namespace aeropilot::metrics
