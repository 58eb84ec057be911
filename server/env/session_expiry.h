// Idle Session streams end (issue 13, class 9): a stream that sends no
// message for `session_idle_timeout_s` is finished and its episodes freed,
// and when a Reset finds the server full, streams idle at least
// `session_reclaim_idle_s` are ended to make room, so
// a few idle streams cannot lock every other client out.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <unordered_set>

#include <grpcpp/support/status.h>

namespace aeropilot::env {

// A stream that can be ended while idle (the Session reactor).
class ExpirableSession {
 public:
  virtual ~ExpirableSession() = default;
  // If idle (no message in process or being written) since before
  // cutoff_ns: frees its episodes, marks the stream finished and returns
  // true; the caller then calls FinishExpired with the status to send.
  virtual bool EndIfIdleSince(int64_t cutoff_ns) = 0;
  virtual void FinishExpired(const grpc::Status& status) = 0;
};

class SessionExpiry {
 public:
  // Starts the expiry thread if idle_timeout_s is finite.
  SessionExpiry(double idle_timeout_s, double reclaim_idle_s);
  ~SessionExpiry();
  SessionExpiry(const SessionExpiry&) = delete;
  SessionExpiry& operator=(const SessionExpiry&) = delete;

  // A stream starts / goes (Remove before it is destroyed; after Remove
  // returns, no call into it is running or will be made).
  void Add(ExpirableSession* session);
  void Remove(ExpirableSession* session);

  // Ends the streams idle longer than the timeout; returns how many.
  uint32_t ExpireIdle();
  // Ends the streams idle at least reclaim_idle_s (the server is full);
  // returns how many.
  uint32_t Reclaim();

 private:
  uint32_t EndIdleSince(int64_t cutoff_ns, const grpc::Status& status);
  void Loop();

  const double idle_timeout_s_;
  const double reclaim_idle_s_;
  std::mutex mu_;  // guards sessions_; held while calling into them
  std::unordered_set<ExpirableSession*> sessions_;

  std::mutex loop_mu_;
  std::condition_variable loop_cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace aeropilot::env
