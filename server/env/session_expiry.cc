#include "server/env/session_expiry.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "server/env/episode_registry.h"
#include "server/env/seconds_text.h"

namespace aeropilot::env {
namespace {

int64_t CutoffNs(double idle_s) {
  return NowNs() - static_cast<int64_t>(idle_s * 1e9);
}

}  // namespace

SessionExpiry::SessionExpiry(double idle_timeout_s, double reclaim_idle_s)
    : idle_timeout_s_(idle_timeout_s), reclaim_idle_s_(reclaim_idle_s) {
  if (std::isfinite(idle_timeout_s_)) thread_ = std::thread([this] { Loop(); });
}

SessionExpiry::~SessionExpiry() {
  {
    std::lock_guard<std::mutex> lock(loop_mu_);
    stop_ = true;
  }
  loop_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void SessionExpiry::Add(ExpirableSession* session) {
  std::lock_guard<std::mutex> lock(mu_);
  sessions_.insert(session);
}

void SessionExpiry::Remove(ExpirableSession* session) {
  std::lock_guard<std::mutex> lock(mu_);
  sessions_.erase(session);
}

uint32_t SessionExpiry::EndIdleSince(int64_t cutoff_ns, const grpc::Status& status) {
  std::vector<ExpirableSession*> ended;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (ExpirableSession* s : sessions_) {
      if (s->EndIfIdleSince(cutoff_ns)) ended.push_back(s);
    }
    for (ExpirableSession* s : ended) sessions_.erase(s);
  }
  // Outside mu_: finishing may run the stream's OnDone (and its Remove) here.
  // An ended stream is not destroyed before it is finished.
  for (ExpirableSession* s : ended) s->FinishExpired(status);
  return static_cast<uint32_t>(ended.size());
}

uint32_t SessionExpiry::ExpireIdle() {
  if (!std::isfinite(idle_timeout_s_)) return 0;
  const uint32_t n = EndIdleSince(
      CutoffNs(idle_timeout_s_),
      grpc::Status(grpc::StatusCode::UNAVAILABLE,
                   "Session stream idle for " + SecondsText(idle_timeout_s_) +
                       " s (session-idle-timeout-s): ended, its episodes freed; open a new "
                       "stream"));
  if (n > 0) spdlog::info("ended {} Session streams idle for {} s", n, idle_timeout_s_);
  return n;
}

uint32_t SessionExpiry::Reclaim() {
  if (!std::isfinite(reclaim_idle_s_)) return 0;
  const uint32_t n = EndIdleSince(
      CutoffNs(reclaim_idle_s_),
      grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                   "Session stream ended to make room: the server was full (max-episodes) and "
                   "this stream had been idle at least " + SecondsText(reclaim_idle_s_) +
                       " s (session-reclaim-idle-s); its episodes were freed"));
  if (n > 0) spdlog::info("server full: ended {} Session streams idle for {} s", n, reclaim_idle_s_);
  return n;
}

void SessionExpiry::Loop() {
  const double interval = std::clamp(idle_timeout_s_ / 4.0, 0.01, 1.0);
  const auto period = std::chrono::duration<double>(interval);
  std::unique_lock<std::mutex> lock(loop_mu_);
  while (!loop_cv_.wait_for(lock, period, [this] { return stop_; })) {
    lock.unlock();
    ExpireIdle();
    lock.lock();
  }
}

}  // namespace aeropilot::env
