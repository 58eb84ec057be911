// The fair scheduler without gRPC: the round-robin order of slices across
// tenants (SliceQueue, deterministic: no threads, its own clock), deadline
// cancellation, the per-request work limit, deferral, and the threaded
// scheduler covering every item exactly once from many callers.
#include <algorithm>
#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "server/env/fair_scheduler.h"
#include "server/env/slice_queue.h"

namespace aeropilot::env {
namespace {

using std::chrono::seconds;

const std::function<uint64_t(size_t)> kUnitCost = [](size_t) -> uint64_t { return 1; };
const std::function<void(size_t, size_t)> kNoWork = [](size_t, size_t) {};

SliceJob Job(size_t n, uint64_t budget, Deadline deadline = Deadline::max()) {
  SliceJob job;
  job.n = n;
  job.cost = &kUnitCost;
  job.run = &kNoWork;
  job.slice_budget = budget;
  job.deadline = deadline;
  return job;
}

Deadline T0() { return Deadline() + seconds(1000); }

// Which tenant each slice handed out belonged to, until the queue is empty.
std::string Order(SliceQueue& queue, const std::vector<std::pair<char, SliceJob*>>& jobs) {
  std::string order;
  std::vector<SliceJob*> cancelled;
  while (auto slice = queue.Next(T0(), &cancelled)) {
    for (const auto& [name, job] : jobs) {
      if (job == slice->job) order += name;
    }
    SliceQueue::Finish(*slice);
  }
  return order;
}

TEST(SliceQueue, HandsOutSlicesRoundRobinAcrossTenants) {
  SliceQueue queue;
  SliceJob a = Job(40, 10), b = Job(40, 10), c = Job(5, 10);
  queue.Push(1, &a);
  queue.Push(2, &b);
  queue.Push(3, &c);
  // c's one slice comes in the first turn, not after a's and b's 4 slices each.
  EXPECT_EQ(Order(queue, {{'a', &a}, {'b', &b}, {'c', &c}}), "abcababab");
  EXPECT_TRUE(a.done() && b.done() && c.done());
}

TEST(SliceQueue, ALateLightTenantWaitsOneSliceOfEachBusyTenant) {
  SliceQueue queue;
  SliceJob a = Job(100, 10), b = Job(100, 10), c = Job(100, 10), d = Job(100, 10);
  queue.Push(1, &a);
  queue.Push(2, &b);
  queue.Push(3, &c);
  queue.Push(4, &d);
  std::vector<SliceJob*> cancelled;
  for (int i = 0; i < 6; ++i) SliceQueue::Finish(*queue.Next(T0(), &cancelled));  // a b c d a b
  SliceJob light = Job(1, 10);
  queue.Push(5, &light);
  std::string order;
  for (int i = 0; i < 5; ++i) {
    const Slice s = *queue.Next(T0(), &cancelled);
    order += s.job == &light ? 'L' : (s.job == &a ? 'a' : s.job == &b ? 'b' : s.job == &c ? 'c' : 'd');
    SliceQueue::Finish(s);
  }
  EXPECT_EQ(order, "cdabL");
}

TEST(SliceQueue, SlicesStopAtTheirBudgetAndCoverTheJobOnce) {
  SliceQueue queue;
  const std::function<uint64_t(size_t)> cost = [](size_t i) -> uint64_t { return i % 2 ? 1000 : 1; };
  SliceJob job = Job(9, 1001);
  job.cost = &cost;
  queue.Push(7, &job);
  std::vector<std::pair<size_t, size_t>> ranges;
  std::vector<SliceJob*> cancelled;
  while (auto s = queue.Next(T0(), &cancelled)) {
    ranges.emplace_back(s->begin, s->end);
    SliceQueue::Finish(*s);
  }
  // Items cost 1, 1000, 1, 1000, ...: a slice closes once it reaches 1001.
  const std::vector<std::pair<size_t, size_t>> want = {{0, 2}, {2, 4}, {4, 6}, {6, 8}, {8, 9}};
  EXPECT_EQ(ranges, want);
  EXPECT_TRUE(job.done());
}

TEST(SliceQueue, OneTenantsJobsRunInArrivalOrder) {
  SliceQueue queue;
  SliceJob first = Job(20, 10), second = Job(10, 10), other = Job(30, 10);
  queue.Push(1, &first);
  queue.Push(1, &second);
  queue.Push(2, &other);
  EXPECT_EQ(Order(queue, {{'1', &first}, {'2', &second}, {'o', &other}}), "1o1o2o");
}

TEST(SliceQueue, AJobPastItsDeadlineBeforeItStartsIsCancelledWhole) {
  SliceQueue queue;
  SliceJob late = Job(30, 10, T0() - seconds(1));
  SliceJob started = Job(30, 10, T0() + seconds(1));
  queue.Push(1, &late);
  queue.Push(2, &started);
  std::vector<SliceJob*> cancelled;
  const Slice s = *queue.Next(T0(), &cancelled);
  EXPECT_EQ(s.job, &started);
  ASSERT_EQ(cancelled.size(), 1u);
  EXPECT_EQ(cancelled[0], &late);
  EXPECT_TRUE(late.cancelled && late.done());
  EXPECT_EQ(late.next, 0u);  // none of it handed out
  SliceQueue::Finish(s);
  // Once started, a job runs to the end even after its deadline.
  cancelled.clear();
  size_t handed = s.end;
  while (auto t = queue.Next(T0() + seconds(5), &cancelled)) {
    handed = t->end;
    SliceQueue::Finish(*t);
  }
  EXPECT_TRUE(cancelled.empty());
  EXPECT_EQ(handed, 30u);
  EXPECT_TRUE(started.done() && !started.cancelled);
}

TEST(SliceQueue, ACallerTakesItsOwnJobsSlicesOutOfTurn) {
  SliceQueue queue;
  SliceJob a = Job(30, 10), mine = Job(20, 10);
  queue.Push(1, &a);
  queue.Push(2, &mine);
  std::vector<SliceJob*> cancelled;
  const Slice own1 = *queue.NextOf(&mine, T0());
  EXPECT_EQ(own1.begin, 0u);
  EXPECT_EQ(own1.end, 10u);
  const Slice own2 = *queue.NextOf(&mine, T0());
  EXPECT_EQ(own2.end, 20u);
  EXPECT_FALSE(queue.NextOf(&mine, T0()).has_value());  // all handed out
  EXPECT_EQ(queue.tenants(), 1u);  // tenant 2 has no turn left to take
  EXPECT_FALSE(SliceQueue::Finish(own1));
  EXPECT_TRUE(SliceQueue::Finish(own2));
  EXPECT_EQ(Order(queue, {{'a', &a}}), "aaa");
  // Past its deadline before it started: cancelled, and out of the ring.
  SliceJob late = Job(5, 10, T0() - seconds(1));
  queue.Push(3, &late);
  EXPECT_FALSE(queue.NextOf(&late, T0()).has_value());
  EXPECT_TRUE(late.cancelled && late.done());
  EXPECT_TRUE(queue.empty());
  EXPECT_FALSE(queue.Next(T0(), &cancelled).has_value());
}

SchedulerOptions Options(int workers) {
  SchedulerOptions o;
  o.workers = workers;
  o.runners = 2;
  o.inline_substeps = 16;
  o.slice_substeps = 64;
  o.max_request_substeps = 100000;
  return o;
}

TEST(FairScheduler, CoversTheRangeOnceFromManyCallers) {
  FairScheduler scheduler(Options(3));
  std::vector<std::thread> callers;
  std::atomic<int> bad{0};
  for (int c = 0; c < 4; ++c) {
    callers.emplace_back([&, c] {
      for (int rep = 0; rep < 100; ++rep) {
        const size_t n = static_cast<size_t>(1 + (rep * 37 + c) % 3000);
        std::vector<std::atomic<int>> hits(n);
        WorkOrder order;
        order.tenant = static_cast<TenantId>(c % 2);
        const absl::Status s = scheduler.ParallelFor(n, order, kUnitCost, [&](size_t b, size_t e) {
          for (size_t i = b; i < e; ++i) hits[i].fetch_add(1);
        });
        if (!s.ok()) ++bad;
        for (auto& h : hits) {
          if (h.load() != 1) ++bad;
        }
      }
    });
  }
  for (auto& t : callers) t.join();
  EXPECT_EQ(bad.load(), 0);
}

TEST(FairScheduler, LightWorkRunsOnTheCallerAndHeavyWorkDefersWhenAsked) {
  FairScheduler scheduler(Options(2));
  const auto me = std::this_thread::get_id();
  bool on_caller = false;
  WorkOrder order;
  order.may_defer = true;
  ASSERT_TRUE(scheduler.ParallelFor(16, order, kUnitCost, [&](size_t b, size_t e) {
    EXPECT_EQ(b, 0u);
    EXPECT_EQ(e, 16u);
    on_caller = std::this_thread::get_id() == me;
  }).ok());
  EXPECT_TRUE(on_caller);
  bool ran = false;
  const absl::Status deferred =
      scheduler.ParallelFor(17, order, kUnitCost, [&](size_t, size_t) { ran = true; });
  EXPECT_TRUE(IsDeferred(deferred)) << deferred;
  EXPECT_FALSE(ran);
  EXPECT_FALSE(IsDeferred(absl::UnavailableError("x")));
}

TEST(FairScheduler, RefusesWorkOverTheLimitOrPastTheDeadlineWithoutRunningIt) {
  FairScheduler scheduler(Options(2));
  bool ran = false;
  const auto fn = [&](size_t, size_t) { ran = true; };
  const absl::Status big = scheduler.ParallelFor(100001, WorkOrder{}, kUnitCost, fn);
  EXPECT_EQ(big.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(std::string(big.message()).find("max-request-substeps of 100000"), std::string::npos)
      << big;
  WorkOrder late;
  late.deadline = std::chrono::system_clock::now() - seconds(1);
  const absl::Status expired = scheduler.ParallelFor(1, late, kUnitCost, fn);
  EXPECT_EQ(expired.code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_NE(std::string(expired.message()).find("nothing was applied"), std::string::npos);
  EXPECT_FALSE(ran);
  EXPECT_TRUE(scheduler.ParallelFor(0, late, kUnitCost, fn).ok());
}

TEST(FairScheduler, RunsEverySubmittedBodyOnARunner) {
  std::atomic<int> ran{0};
  {
    FairScheduler scheduler(Options(1));
    for (int i = 0; i < 50; ++i) {
      scheduler.Submit(static_cast<TenantId>(i % 3), [&] {
        const absl::Status s = scheduler.ParallelFor(200, WorkOrder{}, kUnitCost, kNoWork);
        if (s.ok()) ++ran;
      });
    }
  }  // the destructor runs what was submitted
  EXPECT_EQ(ran.load(), 50);
}

}  // namespace
}  // namespace aeropilot::env
