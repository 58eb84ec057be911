#include "server/env/fair_scheduler.h"

#include <algorithm>
#include <string>

#include "absl/strings/cord.h"

namespace aeropilot::env {
namespace {

constexpr char kDeferredPayload[] = "aeropilot.env/deferred";

Deadline Now() { return std::chrono::system_clock::now(); }

absl::Status NotStarted() {
  return absl::DeadlineExceededError(
      "the deadline passed before the work started; nothing was applied");
}

}  // namespace

absl::Status DeferredStatus() {
  absl::Status s = absl::UnavailableError("deferred to a runner (internal; never sent)");
  s.SetPayload(kDeferredPayload, absl::Cord("1"));
  return s;
}

bool IsDeferred(const absl::Status& status) {
  return !status.ok() && status.GetPayload(kDeferredPayload).has_value();
}

FairScheduler::FairScheduler(const SchedulerOptions& options) : options_(options) {
  workers_.reserve(std::max(options_.workers, 0));
  for (int i = 0; i < options_.workers; ++i) workers_.emplace_back([this] { WorkerLoop(); });
  runners_.reserve(std::max(options_.runners, 0));
  for (int i = 0; i < options_.runners; ++i) runners_.emplace_back([this] { RunnerLoop(); });
}

FairScheduler::~FairScheduler() {
  {
    std::lock_guard<std::mutex> lock(bodies_mu_);
    bodies_stop_ = true;
  }
  bodies_cv_.notify_all();
  for (auto& t : runners_) t.join();  // their bodies may still need the workers
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  work_cv_.notify_all();
  for (auto& t : workers_) t.join();
}

// Big jobs are cut so every worker gets a few slices; no slice is smaller
// than the inline budget (hand-offs would cost more than they spread).
uint64_t FairScheduler::SliceBudget(uint64_t total) const {
  const uint64_t spread = total / (4 * std::max<size_t>(workers_.size(), 1));
  return std::clamp<uint64_t>(spread, std::max<uint64_t>(options_.inline_substeps, 1),
                              std::max<uint64_t>(options_.slice_substeps, 1));
}

absl::Status FairScheduler::ParallelFor(size_t n, const WorkOrder& order,
                                        const std::function<uint64_t(size_t)>& cost,
                                        const std::function<void(size_t, size_t)>& fn) {
  if (n == 0) return absl::OkStatus();
  if (order.deadline != Deadline::max() && Now() > order.deadline) return NotStarted();
  uint64_t total = 0;
  for (size_t i = 0; i < n; ++i) total += cost(i);
  if (total > options_.max_request_substeps) {
    return absl::ResourceExhaustedError(
        "the request's work of " + std::to_string(total) +
        " substeps (the sum over its episodes of their substeps) exceeds the per-request limit "
        "max-request-substeps of " + std::to_string(options_.max_request_substeps) +
        "; split it into smaller batches");
  }
  if (workers_.empty() || total <= options_.inline_substeps) {
    fn(0, n);
    return absl::OkStatus();
  }
  if (order.may_defer) return DeferredStatus();

  SliceJob job;
  job.n = n;
  job.cost = &cost;
  job.run = &fn;
  job.slice_budget = SliceBudget(total);
  job.deadline = order.deadline;
  std::unique_lock<std::mutex> lock(mu_);
  slices_.Push(order.tenant, &job);
  work_cv_.notify_all();
  // The caller steps its own request too (no thread sits idle waiting), the
  // workers add slices in turn across clients.
  while (std::optional<Slice> own = slices_.NextOf(&job, Now())) {
    lock.unlock();
    fn(own->begin, own->end);
    lock.lock();
    SliceQueue::Finish(*own);
  }
  done_cv_.wait(lock, [&] { return job.done(); });
  return job.cancelled ? NotStarted() : absl::OkStatus();
}

void FairScheduler::WorkerLoop() {
  std::vector<SliceJob*> cancelled;
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cancelled.clear();
    std::optional<Slice> slice = slices_.Next(Now(), &cancelled);
    if (!cancelled.empty()) done_cv_.notify_all();
    if (!slice) {
      if (stop_) return;
      work_cv_.wait(lock);
      continue;
    }
    // More slices left: wake another worker to take one.
    if (!slices_.empty()) work_cv_.notify_one();
    // The job outlives its slices: its waiter returns only once done().
    lock.unlock();
    (*slice->job->run)(slice->begin, slice->end);
    lock.lock();
    if (SliceQueue::Finish(*slice)) done_cv_.notify_all();
  }
}

void FairScheduler::Submit(TenantId tenant, std::function<void()> body) {
  {
    std::lock_guard<std::mutex> lock(bodies_mu_);
    Bodies& b = bodies_[tenant];
    b.queued.push_back(std::move(body));
    // In the ring iff it has a queued body and may start one.
    if (b.queued.size() == 1 && b.running < kBodiesPerTenant) body_ring_.push_back(tenant);
  }
  bodies_cv_.notify_one();
}

void FairScheduler::RunnerLoop() {
  std::unique_lock<std::mutex> lock(bodies_mu_);
  for (;;) {
    bodies_cv_.wait(lock, [this] { return bodies_stop_ || !body_ring_.empty(); });
    if (body_ring_.empty()) return;  // stopping, nothing left
    const TenantId tenant = body_ring_.front();
    body_ring_.pop_front();
    Bodies& b = bodies_[tenant];
    std::function<void()> body = std::move(b.queued.front());
    b.queued.pop_front();
    ++b.running;
    if (!b.queued.empty() && b.running < kBodiesPerTenant) body_ring_.push_back(tenant);
    lock.unlock();
    body();
    body = nullptr;
    lock.lock();
    Bodies& after = bodies_[tenant];
    --after.running;
    if (!after.queued.empty() && after.running == kBodiesPerTenant - 1) {
      body_ring_.push_back(tenant);
      bodies_cv_.notify_one();
    }
    if (after.queued.empty() && after.running == 0) bodies_.erase(tenant);
  }
}

}  // namespace aeropilot::env
