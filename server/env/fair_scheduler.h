// Runs the stepping of many clients' requests so that none starves another
// (issue 13, class 8). Two kinds of threads:
// - stepping workers run slices of heavy requests, round-robin across
//   tenants (SliceQueue), while each request's waiting caller steps slices
//   of its own request: a client's request waits for at most one slice of
//   each other busy client;
// - runners run whole request bodies (validation, locking, stepping their
//   own slices, waiting for the rest) that the gRPC edge hands over with
//   Submit, so gRPC's own
//   threads, which also answer health checks, never wait on stepping.
//   Bodies are admitted round-robin across tenants too, at most
//   kBodiesPerTenant of one tenant at once.
// Light work (at most `inline_substeps`) runs on the calling thread with no
// hand-off at all: the hot path of single-episode steps.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

#include "absl/status/status.h"
#include "server/env/slice_queue.h"

namespace aeropilot::env {

// How one request's work is scheduled.
struct WorkOrder {
  TenantId tenant = 0;                  // the client (its connection)
  Deadline deadline = Deadline::max();  // work not started by then is not done
  // Work over the inline budget is not run (or queued) but answered with a
  // deferred status (IsDeferred), so a caller on gRPC's threads can Submit
  // the whole request to a runner instead of waiting here.
  bool may_defer = false;
};

struct SchedulerOptions {
  int workers = 1;                         // stepping threads (0: all work inline)
  int runners = 16;                        // request-body threads
  uint64_t inline_substeps = 2048;         // work run on the calling thread
  uint64_t slice_substeps = 16384;         // work of one slice, at most (about)
  uint64_t max_request_substeps = ~0ull;   // RESOURCE_EXHAUSTED past it
};

class FairScheduler {
 public:
  static constexpr int kBodiesPerTenant = 2;

  explicit FairScheduler(const SchedulerOptions& options);
  ~FairScheduler();  // runs the bodies already submitted, then stops
  FairScheduler(const FairScheduler&) = delete;
  FairScheduler& operator=(const FairScheduler&) = delete;

  int workers() const { return static_cast<int>(workers_.size()); }

  // Calls fn(begin, end) over disjoint ranges covering [0, n), item i
  // costing cost(i) substeps, and returns when all have run. Errors, with
  // nothing run: DEADLINE_EXCEEDED if order.deadline passed before the work
  // started (also while it waited for its turn); RESOURCE_EXHAUSTED if the
  // total cost exceeds max_request_substeps; the deferred status (see
  // WorkOrder::may_defer). Once any of it has run, all of it runs. Safe to
  // call from many threads at once; fn and cost must not throw.
  absl::Status ParallelFor(size_t n, const WorkOrder& order,
                           const std::function<uint64_t(size_t)>& cost,
                           const std::function<void(size_t, size_t)>& fn);

  // Runs body on a runner thread, in turn with other tenants' bodies.
  void Submit(TenantId tenant, std::function<void()> body);

 private:
  struct Bodies {
    std::deque<std::function<void()>> queued;
    int running = 0;
  };
  void WorkerLoop();
  void RunnerLoop();
  uint64_t SliceBudget(uint64_t total) const;

  const SchedulerOptions options_;

  std::mutex mu_;  // guards slices_ and the jobs' progress
  std::condition_variable work_cv_;
  std::condition_variable done_cv_;  // a job finished or was cancelled
  SliceQueue slices_;
  bool stop_ = false;

  std::mutex bodies_mu_;
  std::condition_variable bodies_cv_;
  std::unordered_map<TenantId, Bodies> bodies_;
  std::deque<TenantId> body_ring_;  // tenants with a queued body they may start
  bool bodies_stop_ = false;

  std::vector<std::thread> workers_;
  std::vector<std::thread> runners_;
};

// The status ParallelFor answers for deferred work, and its test.
absl::Status DeferredStatus();
bool IsDeferred(const absl::Status& status);

}  // namespace aeropilot::env
