#include "server/env/slice_queue.h"

#include <algorithm>

namespace aeropilot::env {

void SliceQueue::Push(TenantId tenant, SliceJob* job) {
  job->tenant = tenant;
  auto& queue = jobs_[tenant];
  if (queue.empty()) ring_.push_back(tenant);
  queue.push_back(job);
}

Slice SliceQueue::Cut(SliceJob* job) {
  job->started = true;
  Slice slice{job, job->next, job->next};
  uint64_t work = 0;
  do {
    work += (*job->cost)(slice.end);
    ++slice.end;
  } while (slice.end < job->n && work < job->slice_budget);
  job->next = slice.end;
  ++job->slices_out;
  return slice;
}

void SliceQueue::Retire(SliceJob* job) {
  auto it = jobs_.find(job->tenant);
  if (it == jobs_.end()) return;
  auto& queue = it->second;
  queue.erase(std::remove(queue.begin(), queue.end(), job), queue.end());
  if (queue.empty()) {
    jobs_.erase(it);
    ring_.erase(std::remove(ring_.begin(), ring_.end(), job->tenant), ring_.end());
  }
}

std::optional<Slice> SliceQueue::Next(Deadline now, std::vector<SliceJob*>* cancelled) {
  while (!ring_.empty()) {
    const TenantId tenant = ring_.front();
    ring_.pop_front();
    auto it = jobs_.find(tenant);
    auto& queue = it->second;
    SliceJob* job = queue.front();
    if (!job->started && now > job->deadline) {
      job->cancelled = true;
      cancelled->push_back(job);
      queue.pop_front();
      if (queue.empty()) {
        jobs_.erase(it);
      } else {
        ring_.push_front(tenant);  // its next job, same turn
      }
      continue;
    }
    const Slice slice = Cut(job);
    if (job->next == job->n) queue.pop_front();
    if (queue.empty()) {
      jobs_.erase(it);
    } else {
      ring_.push_back(tenant);
    }
    return slice;
  }
  return std::nullopt;
}

std::optional<Slice> SliceQueue::NextOf(SliceJob* job, Deadline now) {
  if (job->cancelled || job->next == job->n) return std::nullopt;
  if (!job->started && now > job->deadline) {
    job->cancelled = true;
    Retire(job);
    return std::nullopt;
  }
  const Slice slice = Cut(job);
  if (job->next == job->n) Retire(job);
  return slice;
}

bool SliceQueue::Finish(const Slice& slice) {
  --slice.job->slices_out;
  return slice.job->done();
}

}  // namespace aeropilot::env
