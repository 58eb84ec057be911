// A fixed pool of worker threads that splits index ranges (batches of
// episodes) into chunks. The calling thread takes chunks too, so a pool of N
// workers steps a batch on N + 1 threads; small ranges run inline on the
// caller with no hand-off at all. Never one thread per episode.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace aeropilot::env {

class ThreadPool {
 public:
  // `workers` threads (0: none, everything runs on the caller).
  explicit ThreadPool(int workers);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int workers() const { return static_cast<int>(threads_.size()); }

  // Calls fn(begin, end) over disjoint chunks covering [0, n) and returns when
  // all have run. Ranges of at most `inline_below` indices run on the caller.
  // Safe to call from several threads at once (their chunks interleave).
  // fn must not throw.
  void ParallelFor(size_t n, size_t inline_below,
                   const std::function<void(size_t, size_t)>& fn);

 private:
  struct Job;
  void WorkerLoop();
  static void RunChunks(Job& job);

  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::shared_ptr<Job>> queue_;  // one entry per helper wanted
  bool stop_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace aeropilot::env
