#include "server/env/thread_pool.h"

#include <algorithm>
#include <atomic>

namespace aeropilot::env {

struct ThreadPool::Job {
  const std::function<void(size_t, size_t)>* fn = nullptr;
  size_t n = 0;
  size_t chunk = 1;
  size_t chunks = 0;
  std::atomic<size_t> next{0};
  std::atomic<size_t> done{0};
  std::mutex mu;
  std::condition_variable cv;
};

ThreadPool::ThreadPool(int workers) {
  threads_.reserve(std::max(workers, 0));
  for (int i = 0; i < workers; ++i) threads_.emplace_back([this] { WorkerLoop(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_) t.join();
}

void ThreadPool::RunChunks(Job& job) {
  size_t finished = 0;
  for (;;) {
    const size_t c = job.next.fetch_add(1, std::memory_order_relaxed);
    if (c >= job.chunks) break;
    const size_t begin = c * job.chunk;
    const size_t end = std::min(job.n, begin + job.chunk);
    (*job.fn)(begin, end);
    ++finished;
  }
  if (finished == 0) return;
  if (job.done.fetch_add(finished, std::memory_order_acq_rel) + finished == job.chunks) {
    std::lock_guard<std::mutex> lock(job.mu);
    job.cv.notify_all();
  }
}

void ThreadPool::WorkerLoop() {
  for (;;) {
    std::shared_ptr<Job> job;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [this] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stop_
      job = std::move(queue_.front());
      queue_.pop_front();
    }
    RunChunks(*job);
  }
}

void ThreadPool::ParallelFor(size_t n, size_t inline_below,
                             const std::function<void(size_t, size_t)>& fn) {
  if (n == 0) return;
  if (threads_.empty() || n <= inline_below) {
    fn(0, n);
    return;
  }
  const size_t participants = threads_.size() + 1;
  // A few chunks per participant balances uneven episodes (substeps differ)
  // without paying much per chunk.
  const size_t target_chunks = participants * 4;
  const size_t chunk = std::max<size_t>(std::max<size_t>(inline_below / 2, 1),
                                        (n + target_chunks - 1) / target_chunks);
  auto job = std::make_shared<Job>();
  job->fn = &fn;
  job->n = n;
  job->chunk = chunk;
  job->chunks = (n + chunk - 1) / chunk;
  const size_t helpers = std::min(threads_.size(), job->chunks - 1);
  if (helpers > 0) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      for (size_t i = 0; i < helpers; ++i) queue_.push_back(job);
    }
    if (helpers == 1) {
      cv_.notify_one();
    } else {
      cv_.notify_all();
    }
  }
  RunChunks(*job);
  if (job->done.load(std::memory_order_acquire) != job->chunks) {
    std::unique_lock<std::mutex> lock(job->mu);
    job->cv.wait(lock, [&] { return job->done.load(std::memory_order_acquire) == job->chunks; });
  }
}

}  // namespace aeropilot::env
