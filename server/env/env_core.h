// The environment service without its transport: Reset / Step / Close /
// GetSpec / Stats over the episode registry, shared by the unary RPCs and the
// Session stream. Every request is validated whole before anything changes
// (all-or-nothing); errors are absl::Status values (the gRPC edge maps them
// with ToGrpcStatus) whose message names the field ("steps[3].action: ...").
// Reset and Step take either wire form of a batch, per-episode items or
// columns (env.proto), through one validation and one row loop (StepBatch /
// ResetBatch read the rows, StepResults / ResetResults write the reply in
// the request's form).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_set>

#include "absl/status/status.h"
#include "aeropilot/v1/env.pb.h"
#include "server/env/config.h"
#include "server/env/episode_registry.h"
#include "server/env/fair_scheduler.h"

namespace aeropilot::env {

// The party a request comes from: the unary RPCs (one shared owner, episodes
// under an idle lease) or one Session stream (owns its episodes).
struct Caller {
  OwnerId owner = kUnaryOwner;
  // Session streams only: the ids of the live episodes the stream owns. Used
  // by one request at a time (a stream processes its messages in order).
  std::unordered_set<EpisodeId> episodes;
  // How this caller's work is scheduled (client, deadline, deferral).
  WorkOrder work;
  bool is_session() const { return owner != kUnaryOwner; }
};

// A Reset item's work, in substeps, for scheduling and max_request_substeps.
inline constexpr uint64_t kResetItemSubsteps = 8;

class EnvCore {
 public:
  explicit EnvCore(const EnvServerConfig& config);
  ~EnvCore();  // stops the reaper
  EnvCore(const EnvCore&) = delete;
  EnvCore& operator=(const EnvCore&) = delete;

  const EnvServerConfig& config() const { return config_; }
  const v1::GetSpecResponse& spec() const { return spec_; }

  absl::Status Reset(const v1::ResetRequest& request, Caller& caller, v1::ResetResponse* response);
  absl::Status Step(const v1::StepRequest& request, Caller& caller, v1::StepResponse* response);
  absl::Status Close(const v1::CloseRequest& request, Caller& caller, v1::CloseResponse* response);
  void Stats(v1::StatsResponse* response) const;

  // A Session stream starts / ends; ending frees every episode it owns.
  void OpenSession(Caller* caller);
  void EndSession(Caller& caller);

  // Frees unary episodes idle longer than the expiry (the reaper thread calls
  // this; tests may too). Returns how many.
  uint32_t ReapExpired();

  // Called when a Reset finds the server full: ends idle Session streams
  // (their episodes freed) and returns how many it ended. Set once,
  // before serving (the Session transport's).
  void SetSessionReclaimer(std::function<uint32_t()> reclaim) { reclaim_ = std::move(reclaim); }

  Caller& unary_caller() { return unary_; }
  FairScheduler& scheduler() { return scheduler_; }
  int workers() const { return scheduler_.workers(); }
  uint32_t live_episodes() const { return registry_.live(); }

 private:
  uint64_t FreshSeed();
  void ReaperLoop();

  const EnvServerConfig config_;
  const v1::GetSpecResponse spec_;
  EpisodeRegistry registry_;
  FairScheduler scheduler_;
  Caller unary_;
  std::function<uint32_t()> reclaim_;

  std::atomic<uint64_t> next_session_{1};
  std::atomic<uint64_t> seed_counter_;
  const uint64_t seed_base_;

  std::atomic<uint64_t> live_sessions_{0};
  std::atomic<uint64_t> sessions_opened_{0};
  std::atomic<uint64_t> episodes_created_{0};
  std::atomic<uint64_t> env_steps_{0};
  std::atomic<uint64_t> episodes_expired_{0};

  std::mutex reaper_mu_;
  std::condition_variable reaper_cv_;
  bool reaper_stop_ = false;
  std::thread reaper_;
};

// Host name, for Stats.server_id when none is configured.
std::string HostName();

}  // namespace aeropilot::env
