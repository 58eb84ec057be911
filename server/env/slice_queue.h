// The order in which heavy requests' work runs: each request (a job of n
// items) is cut into slices of bounded work, and slices are handed out
// round-robin across tenants (clients), one slice per tenant per turn, so a
// client with one small request waits for at most one slice of each other
// active client, whatever the size of their requests. Within a tenant, jobs
// run in arrival order. A job whose deadline has passed before its first
// slice is handed out is cancelled whole: none of it runs.
//
// A plain data structure (no threads, no locks): FairScheduler drives it
// under its mutex, and tests drive it directly with their own clock.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <unordered_map>
#include <vector>

namespace aeropilot::env {

using TenantId = uint64_t;
// gRPC deadlines are wall-clock time points.
using Deadline = std::chrono::system_clock::time_point;

// One request's work: items [0, n), item i costing cost(i) substeps.
struct SliceJob {
  size_t n = 0;
  const std::function<uint64_t(size_t)>* cost = nullptr;
  const std::function<void(size_t, size_t)>* run = nullptr;  // the work (for the driver)
  uint64_t slice_budget = 1;  // a slice stops once its items cost this much
  Deadline deadline = Deadline::max();
  TenantId tenant = 0;  // set by Push

  // Progress, kept by SliceQueue and its driver.
  size_t next = 0;          // first item not yet handed out
  size_t slices_out = 0;    // handed out and not yet finished (Finish)
  bool started = false;     // a slice was handed out
  bool cancelled = false;   // the deadline passed before it started
  bool done() const { return cancelled || (next == n && slices_out == 0); }
};

struct Slice {
  SliceJob* job = nullptr;
  size_t begin = 0;
  size_t end = 0;
};

class SliceQueue {
 public:
  // Queues `job` (not owned; it must outlive its slices) behind the
  // tenant's earlier jobs.
  void Push(TenantId tenant, SliceJob* job);

  // The next slice in round-robin order, or nullopt if no work is queued.
  // Jobs found past their deadline before they started are cancelled and
  // appended to `cancelled` (the driver wakes their waiters).
  std::optional<Slice> Next(Deadline now, std::vector<SliceJob*>* cancelled);

  // The next slice of `job` itself, out of turn (its waiting caller steps its
  // own request too), or nullopt if all of it is handed out or it was
  // cancelled (past its deadline before it started; then job->cancelled).
  std::optional<Slice> NextOf(SliceJob* job, Deadline now);

  // A slice handed out by Next has run; true if its job is now done.
  static bool Finish(const Slice& slice);

  bool empty() const { return ring_.empty(); }
  size_t tenants() const { return ring_.size(); }

 private:
  static Slice Cut(SliceJob* job);
  // Takes a job that needs no more turns (all handed out, or cancelled) out
  // of its tenant's queue, and the tenant out of the ring if it has no more.
  void Retire(SliceJob* job);

  std::unordered_map<TenantId, std::deque<SliceJob*>> jobs_;  // tenants with unsliced work
  std::deque<TenantId> ring_;  // those tenants, in turn order
};

}  // namespace aeropilot::env
