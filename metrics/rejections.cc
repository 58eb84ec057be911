#include "metrics/rejections.h"

#include <atomic>

namespace aeropilot::metrics {
namespace {

std::atomic<RpcMetrics*> process_metrics{nullptr};

}  // namespace

void InstallProcessRpcMetrics(RpcMetrics* metrics) {
  process_metrics.store(metrics, std::memory_order_release);
}

void UninstallProcessRpcMetrics(RpcMetrics* metrics) {
  process_metrics.compare_exchange_strong(metrics, nullptr, std::memory_order_acq_rel);
}

void CountRejectedInStream(std::string_view path, grpc::StatusCode code,
                           std::string_view message) {
  if (RpcMetrics* m = process_metrics.load(std::memory_order_acquire)) {
    m->CountRejected(m->ForPath(path), code, message);
  }
}

void CountLimitHit(std::string_view limit) {
  if (RpcMetrics* m = process_metrics.load(std::memory_order_acquire)) m->CountLimitHit(limit);
}

}  // namespace aeropilot::metrics
