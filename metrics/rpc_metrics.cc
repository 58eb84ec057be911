#include "metrics/rpc_metrics.h"

#include "metrics/limit_name.h"

namespace aeropilot::metrics {

const prometheus::Histogram::BucketBoundaries& RequestDurationBuckets() {
  static const prometheus::Histogram::BucketBoundaries buckets = {
      0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1,
      0.25,   0.5,     1.0,    2.5,   5.0,    10.0,  30.0, 60.0,  300.0};
  return buckets;
}

const char* StatusCodeName(grpc::StatusCode code) {
  static constexpr const char* kNames[] = {
      "OK",        "CANCELLED",         "UNKNOWN",        "INVALID_ARGUMENT",
      "DEADLINE_EXCEEDED", "NOT_FOUND", "ALREADY_EXISTS", "PERMISSION_DENIED",
      "RESOURCE_EXHAUSTED", "FAILED_PRECONDITION", "ABORTED", "OUT_OF_RANGE",
      "UNIMPLEMENTED", "INTERNAL", "UNAVAILABLE", "DATA_LOSS", "UNAUTHENTICATED"};
  const int i = static_cast<int>(code);
  return i >= 0 && i < 17 ? kNames[i] : "UNKNOWN";
}

RpcMetrics::RpcMetrics(prometheus::Registry& registry)
    : requests_(prometheus::BuildCounter()
                    .Name("aeropilot_rpc_requests_total")
                    .Help("gRPC calls finished (a stream is one call), by method and status code")
                    .Register(registry)),
      duration_(prometheus::BuildHistogram()
                    .Name("aeropilot_rpc_request_duration_seconds")
                    .Help("Time from a call's start to its status, by method and status code")
                    .Register(registry)),
      in_flight_(prometheus::BuildGauge()
                     .Name("aeropilot_rpc_requests_in_flight")
                     .Help("gRPC calls started and not yet finished (open streams included)")
                     .Register(registry)),
      rejected_(prometheus::BuildCounter()
                    .Name("aeropilot_rpc_rejected_requests_total")
                    .Help("Requests answered with an error status (calls, and stream messages "
                          "answered in-band), by code and, for RESOURCE_EXHAUSTED, the limit")
                    .Register(registry)),
      limit_hits_(prometheus::BuildCounter()
                      .Name("aeropilot_limit_rejections_total")
                      .Help("Requests refused because they would exceed a configured limit")
                      .Register(registry)) {}

RpcMetrics::Method& RpcMetrics::ForPath(std::string_view path_view) {
  // absl's hash takes absl::string_view (not std's in Debian's abseil).
  absl::string_view path(path_view.data(), path_view.size());
  {
    absl::ReaderMutexLock lock(&mu_);
    if (auto it = methods_.find(path); it != methods_.end()) return *it->second;
  }
  absl::MutexLock lock(&mu_);
  // A client may call paths no service registered: past this many, they share
  // one series, so the label set stays bounded.
  constexpr size_t kMaxPaths = 256;
  if (methods_.size() >= kMaxPaths && !methods_.contains(path)) path = "/other/other";
  auto& slot = methods_[std::string(path)];
  if (!slot) {
    std::string service(path), method;
    if (const size_t slash = path.rfind('/'); path.size() > 1 && path[0] == '/' &&
                                              slash != 0 && slash != std::string_view::npos) {
      service = std::string(path.substr(1, slash - 1));
      method = std::string(path.substr(slash + 1));
    }
    slot.reset(new Method(this, std::move(service), std::move(method)));
  }
  return *slot;
}

RpcMetrics::Method::Method(RpcMetrics* owner, std::string service, std::string method)
    : owner_(owner),
      service_(std::move(service)),
      method_(std::move(method)),
      in_flight_(&owner->in_flight_.Add({{"service", service_}, {"method", method_}})) {}

RpcMetrics::Method::Series& RpcMetrics::Method::SeriesFor(grpc::StatusCode code) {
  int i = static_cast<int>(code);
  if (i < 0 || i >= kCodes) i = static_cast<int>(grpc::StatusCode::UNKNOWN);
  if (Series* s = series_[i].load(std::memory_order_acquire)) return *s;
  absl::MutexLock lock(&owner_->mu_);
  if (Series* s = series_[i].load(std::memory_order_relaxed)) return *s;
  const prometheus::Labels labels = {{"service", service_},
                                     {"method", method_},
                                     {"code", StatusCodeName(static_cast<grpc::StatusCode>(i))}};
  owned_series_[i] = std::make_unique<Series>(
      Series{&owner_->requests_.Add(labels),
             &owner_->duration_.Add(labels, RequestDurationBuckets())});
  series_[i].store(owned_series_[i].get(), std::memory_order_release);
  return *owned_series_[i];
}

void RpcMetrics::Method::Finished(grpc::StatusCode code, std::string_view message,
                                  double seconds) {
  in_flight_->Decrement();
  Series& s = SeriesFor(code);
  s.requests->Increment();
  s.duration->Observe(seconds);
  // A cancelled call was given up by its client (or its broken stream), not refused.
  if (code != grpc::StatusCode::OK && code != grpc::StatusCode::CANCELLED) {
    owner_->CountRejected(*this, code, message);
  }
}

void RpcMetrics::CountRejected(Method& method, grpc::StatusCode code, std::string_view message) {
  const bool limit = code == grpc::StatusCode::RESOURCE_EXHAUSTED;
  const std::string limit_name = limit ? LimitNamedBy(message) : std::string();
  // Rare (errors only): Family::Add finds the existing series by its labels.
  rejected_
      .Add({{"service", method.service_},
            {"method", method.method_},
            {"code", StatusCodeName(code)},
            {"limit", limit_name}})
      .Increment();
  if (limit) CountLimitHit(limit_name);
}

void RpcMetrics::CountLimitHit(std::string_view limit) {
  limit_hits_.Add({{"limit", std::string(limit)}}).Increment();
}

}  // namespace aeropilot::metrics
