#include "server/env/env_core.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <span>
#include <utility>
#include <vector>

#include <spdlog/spdlog.h>

#include "server/env/batch_errors.h"
#include "server/env/batch_results.h"
#include "server/env/reset_batch.h"
#include "server/env/seconds_text.h"
#include "server/env/step_batch.h"
#include "server/protocol/spec.h"
#include "server/sim/options.h"
#include "util/splitmix64.h"

#ifndef AEROPILOT_VERSION
#define AEROPILOT_VERSION "unknown"
#endif

namespace aeropilot::env {
namespace {

// The sim's spec plus this server's limits and version.
v1::GetSpecResponse BuildSpec(const EnvLimits& limits, const rpc::ServerLimits& transport) {
  v1::GetSpecResponse spec;
  protocol::FillSimSpec(&spec);
  auto* l = spec.mutable_limits();
  l->set_max_episodes_per_server(limits.max_episodes);
  l->set_max_episodes_per_session(limits.max_episodes_per_session);
  l->set_max_batch(limits.max_batch);
  l->set_idle_expiry_s(limits.idle_expiry_s);
  l->set_max_message_bytes(limits.max_message_bytes);
  l->set_max_request_substeps(limits.max_request_substeps);
  l->set_session_idle_timeout_s(limits.session_idle_timeout_s);
  l->set_session_reclaim_idle_s(limits.session_reclaim_idle_s);
  l->set_max_connections(transport.max_connections);
  l->set_max_streams_per_connection(transport.max_streams_per_connection);
  l->set_max_calls(transport.max_calls);
  l->set_max_health_watches(transport.max_health_watches);
  l->set_max_unsent_bytes_per_connection(transport.max_unsent_bytes_per_connection);
  l->set_max_unsent_bytes(transport.max_unsent_bytes);
  l->set_max_connection_idle_s(transport.max_connection_idle_s);
  l->set_max_connection_age_s(transport.max_connection_age_s);
  l->set_keepalive_time_s(transport.keepalive_time_s);
  l->set_keepalive_timeout_s(transport.keepalive_timeout_s);
  spec.set_server_version(AEROPILOT_VERSION);
  return spec;
}

uint64_t RandomBase() {
  std::random_device rd;
  return (static_cast<uint64_t>(rd()) << 32) ^ rd() ^
         static_cast<uint64_t>(Clock::now().time_since_epoch().count());
}

SchedulerOptions SchedulingOf(const EnvServerConfig& config) {
  SchedulerOptions s;
  // Heavy work steps on the workers only (its callers wait): one per core.
  s.workers = config.threads > 0 ? config.threads
                                 : std::max(static_cast<int>(std::thread::hardware_concurrency()), 1);
  s.runners = config.request_threads;
  s.inline_substeps = config.inline_substeps;
  s.slice_substeps = config.slice_substeps;
  s.max_request_substeps = config.limits.max_request_substeps;
  return s;
}

uint64_t ResetItemCost(size_t) { return kResetItemSubsteps; }

struct StepScratch {
  StepBatch batch;
  std::vector<Slot*> slots;
  std::vector<Slot*> lock_order;
  std::vector<std::pair<EpisodeId, int>> ids;
};

struct ResetScratch {
  ResetBatch batch;
  std::vector<Slot*> slots;
  std::vector<Slot*> fresh;
  std::vector<Slot*> lock_order;
  std::vector<std::pair<EpisodeId, int>> ids;
  std::vector<uint64_t> seeds;
};

}  // namespace

std::string HostName() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

EnvCore::EnvCore(const EnvServerConfig& config)
    : config_(config),
      spec_(BuildSpec(config.limits, config.transport)),
      registry_(config.limits.max_episodes),
      scheduler_(SchedulingOf(config)),
      seed_counter_(0),
      seed_base_(RandomBase()) {
  if (std::isfinite(config_.limits.idle_expiry_s) && config_.limits.idle_expiry_s > 0) {
    reaper_ = std::thread([this] { ReaperLoop(); });
  }
}

EnvCore::~EnvCore() {
  {
    std::lock_guard<std::mutex> lock(reaper_mu_);
    reaper_stop_ = true;
  }
  reaper_cv_.notify_all();
  if (reaper_.joinable()) reaper_.join();
}

uint64_t EnvCore::FreshSeed() {
  return util::Mix64(seed_base_ + seed_counter_.fetch_add(1, std::memory_order_relaxed));
}

void EnvCore::ReaperLoop() {
  double interval = config_.reaper_interval_s;
  if (!(interval > 0)) interval = std::min(config_.limits.idle_expiry_s / 4.0, 1.0);
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(interval));
  std::unique_lock<std::mutex> lock(reaper_mu_);
  while (!reaper_cv_.wait_for(lock, period, [this] { return reaper_stop_; })) {
    lock.unlock();
    ReapExpired();
    lock.lock();
  }
}

uint32_t EnvCore::ReapExpired() {
  const auto expiry_ns = static_cast<int64_t>(config_.limits.idle_expiry_s * 1e9);
  const uint32_t n = registry_.ReapIdle(NowNs() - expiry_ns);
  if (n > 0) {
    episodes_expired_.fetch_add(n, std::memory_order_relaxed);
    spdlog::debug("expired {} idle unary episodes", n);
  }
  return n;
}

void EnvCore::OpenSession(Caller* caller) {
  caller->owner = next_session_.fetch_add(1, std::memory_order_relaxed);
  caller->episodes.clear();
  live_sessions_.fetch_add(1, std::memory_order_relaxed);
  sessions_opened_.fetch_add(1, std::memory_order_relaxed);
}

void EnvCore::EndSession(Caller& caller) {
  for (EpisodeId id : caller.episodes) {
    Slot* slot = registry_.SlotFor(id);
    if (slot == nullptr) continue;
    std::lock_guard<std::mutex> lock(slot->mu);
    if (EpisodeRegistry::Check(*slot, id, caller.owner) == Lookup::kLive) {
      registry_.Free(*slot, EndReason::kSessionEnded);
    }
  }
  caller.episodes.clear();
  live_sessions_.fetch_sub(1, std::memory_order_relaxed);
}

void EnvCore::Stats(v1::StatsResponse* r) const {
  r->set_live_episodes(registry_.live());
  r->set_live_sessions(live_sessions_.load(std::memory_order_relaxed));
  r->set_episodes_created(episodes_created_.load(std::memory_order_relaxed));
  r->set_env_steps(env_steps_.load(std::memory_order_relaxed));
  r->set_episodes_expired(episodes_expired_.load(std::memory_order_relaxed));
  r->set_sessions_opened(sessions_opened_.load(std::memory_order_relaxed));
  r->set_server_id(config_.server_id.empty() ? HostName() : config_.server_id);
}

absl::Status EnvCore::Step(const v1::StepRequest& request, Caller& caller,
                           v1::StepResponse* response) {
  thread_local StepScratch scratch;
  StepBatch& batch = scratch.batch;
  if (absl::Status decoded = batch.Decode(request, config_.limits.max_batch); !decoded.ok()) {
    return decoded;
  }
  const int n = batch.size();
  auto& slots = scratch.slots;
  slots.resize(n);
  for (int i = 0; i < n; ++i) {
    const EpisodeId id = batch.id(i);
    slots[i] = registry_.SlotFor(id);
    if (slots[i] == nullptr) {
      return NotFound(batch.IdField(i), id, Lookup::kUnknown, caller.is_session(),
                      config_.limits.idle_expiry_s);
    }
  }
  if (n > 1) {
    auto& ids = scratch.ids;
    ids.resize(n);
    for (int i = 0; i < n; ++i) ids[i] = {batch.id(i), i};
    const auto [dup, first] = FindDuplicate(ids);
    if (dup >= 0) return DuplicateInBatch(batch.IdField(dup), batch.id(dup), batch.RowPath(first));
  }

  LockSet locks;
  scratch.lock_order.assign(slots.begin(), slots.end());
  // A caller on gRPC's threads does not wait for episodes busy elsewhere.
  if (!locks.LockAll(scratch.lock_order, !caller.work.may_defer)) return DeferredStatus();

  // Validate every row before stepping any (all-or-nothing).
  for (int i = 0; i < n; ++i) {
    const EpisodeId id = batch.id(i);
    const Slot& slot = *slots[i];
    const Lookup found = EpisodeRegistry::Check(slot, id, caller.owner);
    if (found != Lookup::kLive) {
      return NotFound(batch.IdField(i), id, found, caller.is_session(),
                      config_.limits.idle_expiry_s);
    }
    const sim::Episode& episode = slot.episode;
    if (absl::Status valid = batch.CheckAction(i, episode.config().action_mode); !valid.ok()) {
      return valid;
    }
    if (episode.done()) {
      const bool truncated = episode.step() >= episode.config().max_steps;
      return absl::FailedPreconditionError(
          batch.IdField(i) + ": episode " + std::to_string(id) +
          (truncated ? " is truncated" : " is terminated") + " (step " +
          std::to_string(episode.step()) + "); Reset it before stepping again");
    }
  }

  StepResults results(batch, response);
  const absl::Status ran = scheduler_.ParallelFor(
      n, caller.work, [&](size_t i) -> uint64_t { return slots[i]->episode.config().substeps; },
      [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      const int row = static_cast<int>(i);
      sim::Episode& episode = slots[i]->episode;
      results.Put(row, batch.id(row), episode, episode.Step(batch.action(row)));
    }
  });
  if (!ran.ok()) return ran;  // nothing stepped
  if (!caller.is_session()) {
    const int64_t now = NowNs();
    for (Slot* s : slots) s->last_used_ns.store(now, std::memory_order_relaxed);
  }
  env_steps_.fetch_add(n, std::memory_order_relaxed);
  return absl::OkStatus();
}

absl::Status EnvCore::Reset(const v1::ResetRequest& request, Caller& caller,
                            v1::ResetResponse* response) {
  thread_local ResetScratch scratch;
  ResetBatch& batch = scratch.batch;
  if (absl::Status decoded = batch.Decode(request, config_.limits.max_batch); !decoded.ok()) {
    return decoded;
  }
  const int n = batch.size();

  auto& slots = scratch.slots;
  slots.assign(n, nullptr);
  uint32_t new_count = 0;
  auto& ids = scratch.ids;
  ids.clear();
  for (int i = 0; i < n; ++i) {
    const EpisodeId id = batch.id(i);
    if (id == 0) {
      ++new_count;
      continue;
    }
    slots[i] = registry_.SlotFor(id);
    if (slots[i] == nullptr) {
      return NotFound(batch.IdField(i), id, Lookup::kUnknown, caller.is_session(),
                      config_.limits.idle_expiry_s);
    }
    ids.emplace_back(id, i);
  }
  if (ids.size() > 1) {
    const auto [dup, first] = FindDuplicate(ids);
    if (dup >= 0) return DuplicateInBatch(batch.IdField(dup), batch.id(dup), batch.RowPath(first));
  }
  const std::string list = batch.ListPath();
  if (caller.is_session() &&
      caller.episodes.size() + new_count > config_.limits.max_episodes_per_session) {
    return absl::ResourceExhaustedError(
        list + ": creating " + std::to_string(new_count) +
        " episodes would exceed the per-session limit of " +
        std::to_string(config_.limits.max_episodes_per_session) + " (" +
        std::to_string(caller.episodes.size()) +
        " live on this stream; max-episodes-per-session)");
  }
  auto& fresh = scratch.fresh;
  fresh.clear();
  // A full server first ends Session streams idle long enough, then retries.
  if (!registry_.Allocate(new_count, &fresh) &&
      !(reclaim_ && reclaim_() > 0 && registry_.Allocate(new_count, &fresh))) {
    return absl::ResourceExhaustedError(
        list + ": creating " + std::to_string(new_count) +
        " episodes would exceed the server limit of " + std::to_string(registry_.capacity()) +
        " (max-episodes; " + std::to_string(registry_.live()) + " live; Session streams idle " +
        SecondsText(config_.limits.session_reclaim_idle_s) +
        " s are ended to make room, session-reclaim-idle-s)");
  }
  {
    size_t k = 0;
    for (int i = 0; i < n; ++i) {
      if (slots[i] == nullptr) slots[i] = fresh[k++];
    }
  }

  LockSet locks;
  scratch.lock_order.assign(slots.begin(), slots.end());
  // A caller on gRPC's threads does not wait for episodes busy elsewhere.
  if (!locks.LockAll(scratch.lock_order, !caller.work.may_defer)) {
    registry_.Abandon(fresh);
    return DeferredStatus();
  }
  for (int i = 0; i < n; ++i) {
    const EpisodeId id = batch.id(i);
    if (id == 0) continue;
    const Lookup found = EpisodeRegistry::Check(*slots[i], id, caller.owner);
    if (found != Lookup::kLive) {
      locks.UnlockAll();
      registry_.Abandon(fresh);
      return NotFound(batch.IdField(i), id, found, caller.is_session(),
                      config_.limits.idle_expiry_s);
    }
  }

  auto& seeds = scratch.seeds;
  seeds.resize(n);
  for (int i = 0; i < n; ++i) {
    seeds[i] = batch.request(i).seed ? *batch.request(i).seed : FreshSeed();
  }
  ResetResults results(batch, response);
  const absl::Status ran = scheduler_.ParallelFor(n, caller.work, ResetItemCost,
                                                  [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      const int row = static_cast<int>(i);
      const sim::EpisodeConfig episode_config = ResolveEpisodeConfig(batch.request(row), seeds[i]);
      Slot& slot = *slots[i];
      slot.episode.Reset(episode_config);
      results.Put(row, slot.id(), slot.episode, batch.request(row), episode_config);
    }
  });
  if (!ran.ok()) {  // nothing reset
    locks.UnlockAll();
    registry_.Abandon(fresh);
    return ran;
  }
  const int64_t now = NowNs();
  for (int i = 0; i < n; ++i) {
    Slot& slot = *slots[i];
    if (batch.id(i) == 0) {
      EpisodeRegistry::Publish(slot, caller.owner, now);
      if (caller.is_session()) caller.episodes.insert(slot.id());
    } else {
      slot.last_used_ns.store(now, std::memory_order_relaxed);
    }
  }
  episodes_created_.fetch_add(new_count, std::memory_order_relaxed);
  return absl::OkStatus();
}

absl::Status EnvCore::Close(const v1::CloseRequest& request, Caller& caller,
                            v1::CloseResponse* response) {
  const int n = request.episode_ids_size();
  if (static_cast<uint32_t>(n) > config_.limits.max_batch) {
    return BatchTooLarge("episode_ids", static_cast<size_t>(n), config_.limits.max_batch);
  }
  if (caller.work.may_defer) {
    // On gRPC's threads, episodes busy in another request send this one to a
    // runner rather than wait (checked before any is closed).
    for (int i = 0; i < n; ++i) {
      Slot* slot = registry_.SlotFor(request.episode_ids(i));
      if (slot == nullptr) continue;
      if (!slot->mu.try_lock()) return DeferredStatus();
      slot->mu.unlock();
    }
  }
  uint32_t closed = 0;
  for (int i = 0; i < n; ++i) {
    const EpisodeId id = request.episode_ids(i);
    Slot* slot = registry_.SlotFor(id);
    if (slot == nullptr) continue;
    std::lock_guard<std::mutex> lock(slot->mu);
    if (EpisodeRegistry::Check(*slot, id, caller.owner) != Lookup::kLive) continue;
    registry_.Free(*slot, EndReason::kClosed);
    if (caller.is_session()) caller.episodes.erase(id);
    ++closed;
  }
  response->set_closed(closed);
  return absl::OkStatus();
}

}  // namespace aeropilot::env
