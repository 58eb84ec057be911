#include "server/env/env_core.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <span>
#include <utility>
#include <vector>

#include <spdlog/spdlog.h>

#include "server/protocol/episode_options.h"
#include "server/protocol/episode_result.h"
#include "server/protocol/field_status.h"
#include "server/protocol/spec.h"
#include "server/sim/action_space.h"
#include "server/sim/options.h"
#include "util/splitmix64.h"

#ifndef AEROPILOT_VERSION
#define AEROPILOT_VERSION "unknown"
#endif

namespace aeropilot::env {
namespace {

absl::Status Invalid(const std::string& message) { return absl::InvalidArgumentError(message); }
absl::Status Exhausted(const std::string& message) {
  return absl::ResourceExhaustedError(message);
}

// "<list>[<i>].<member>", e.g. "steps[3].episode_id".
std::string Field(const char* list, int i, const char* member) {
  std::string s = protocol::ItemPath(list, i);
  s += '.';
  s += member;
  return s;
}

// RESOURCE_EXHAUSTED for a request of `n` items in `list` over the limit.
absl::Status BatchTooLarge(const char* list, int n, uint32_t max_batch) {
  return Exhausted(std::string(list) + ": " + std::to_string(n) +
                   " items exceed the batch limit of " + std::to_string(max_batch));
}

// INVALID_ARGUMENT for item `dup` of `list` repeating the id of item `first`.
absl::Status DuplicateInBatch(const char* list, int dup, EpisodeId id, int first) {
  return Invalid(Field(list, dup, "episode_id") + ": episode " + std::to_string(id) +
                 " appears more than once in the batch (also " + list + "[" +
                 std::to_string(first) + "]); each episode at most once per request");
}

// NOT_FOUND for an id that is not a live episode of this caller.
absl::Status NotFound(const std::string& field, EpisodeId id, Lookup why, const Caller& caller,
                      double idle_expiry_s) {
  std::string m = field + ": episode " + std::to_string(id) + " not found";
  switch (why) {
    case Lookup::kLive:
    case Lookup::kUnknown:
      m += " (unknown id, or closed, expired or ended with its stream long ago)";
      break;
    case Lookup::kClosed: m += ": it was closed"; break;
    case Lookup::kExpired: {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%g", idle_expiry_s);
      m += ": it expired after ";
      m += buf;
      m += " s without a Reset or Step";
      break;
    }
    case Lookup::kSessionEnded: m += ": it ended with the Session stream that created it"; break;
    case Lookup::kOtherOwner:
      m += caller.is_session()
               ? ": it is not owned by this Session stream (a stream uses only the episodes it "
                 "created)"
               : ": it belongs to a Session stream, and only that stream can use it";
      break;
  }
  return absl::NotFoundError(m);
}

// The index of the first item (in request order) whose id repeats an earlier
// one, and that earlier item; {-1, -1} if all ids differ. Ignores id 0.
std::pair<int, int> FindDuplicate(std::vector<std::pair<EpisodeId, int>>& ids) {
  std::sort(ids.begin(), ids.end());
  std::pair<int, int> dup{-1, -1};
  for (size_t k = 1; k < ids.size(); ++k) {
    if (ids[k].first == ids[k - 1].first && ids[k].first != 0) {
      // ids[k - 1] is the earliest of the run (pairs sort by index second).
      size_t first = k - 1;
      while (first > 0 && ids[first - 1].first == ids[k].first) --first;
      if (dup.first < 0 || ids[k].second < dup.first) dup = {ids[k].second, ids[first].second};
    }
  }
  return dup;
}

// A cheap pre-check on the hot path: the right length and finite entries
// certainly pass sim::ValidateAction (the one definition of a valid action,
// which builds its message with a stream and is called for anything else).
bool PlainlyValidAction(sim::ActionMode mode, std::span<const double> action) {
  if (action.size() != sim::ActionSpace(mode).size()) return false;
  for (double a : action) {
    if (!std::isfinite(a)) return false;
  }
  return true;
}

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

int WorkersFor(const EnvServerConfig& config) {
  if (config.threads > 0) return config.threads;
  const int hw = static_cast<int>(std::thread::hardware_concurrency());
  return std::max(hw - 1, 1);  // the calling thread steps too
}

struct StepScratch {
  std::vector<Slot*> slots;
  std::vector<Slot*> lock_order;
  std::vector<std::pair<EpisodeId, int>> ids;
};

struct ResetScratch {
  std::vector<sim::EpisodeRequest> requests;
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
      pool_(WorkersFor(config)),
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
  const int n = request.steps_size();
  if (n == 0) return Invalid("steps: empty batch (send at least one episode_id and action)");
  if (static_cast<uint32_t>(n) > config_.limits.max_batch) {
    return BatchTooLarge("steps", n, config_.limits.max_batch);
  }
  thread_local StepScratch scratch;
  auto& slots = scratch.slots;
  slots.resize(n);
  for (int i = 0; i < n; ++i) {
    const EpisodeId id = request.steps(i).episode_id();
    slots[i] = registry_.SlotFor(id);
    if (slots[i] == nullptr) {
      return NotFound(Field("steps", i, "episode_id"), id, Lookup::kUnknown, caller,
                      config_.limits.idle_expiry_s);
    }
  }
  if (n > 1) {
    auto& ids = scratch.ids;
    ids.resize(n);
    for (int i = 0; i < n; ++i) ids[i] = {request.steps(i).episode_id(), i};
    const auto [dup, first] = FindDuplicate(ids);
    if (dup >= 0) {
      return DuplicateInBatch("steps", dup, request.steps(dup).episode_id(), first);
    }
  }

  LockSet locks;
  scratch.lock_order.assign(slots.begin(), slots.end());
  locks.LockAll(scratch.lock_order);

  // Validate every item before stepping any (all-or-nothing).
  for (int i = 0; i < n; ++i) {
    const auto& item = request.steps(i);
    const Slot& slot = *slots[i];
    const Lookup found = EpisodeRegistry::Check(slot, item.episode_id(), caller.owner);
    if (found != Lookup::kLive) {
      return NotFound(Field("steps", i, "episode_id"), item.episode_id(), found, caller,
                      config_.limits.idle_expiry_s);
    }
    const sim::Episode& episode = slot.episode;
    const std::span<const double> action(item.action().data(), item.action().size());
    if (!PlainlyValidAction(episode.config().action_mode, action)) {
      absl::Status valid = sim::ValidateAction(episode.config().action_mode, action);
      if (!valid.ok()) return protocol::PrefixField(protocol::ItemPath("steps", i), valid);
    }
    if (episode.done()) {
      const bool truncated = episode.step() >= episode.config().max_steps;
      return absl::FailedPreconditionError(
          Field("steps", i, "episode_id") + ": episode " + std::to_string(item.episode_id()) +
              (truncated ? " is truncated" : " is terminated") + " (step " +
              std::to_string(episode.step()) + "); Reset it before stepping again");
    }
  }

  auto* results = response->mutable_results();
  results->Reserve(n);
  for (int i = 0; i < n; ++i) results->Add();
  pool_.ParallelFor(n, config_.inline_batch, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      const auto& item = request.steps(static_cast<int>(i));
      sim::Episode& episode = slots[i]->episode;
      const sim::StepOutcome outcome =
          episode.Step(std::span<const double>(item.action().data(), item.action().size()));
      protocol::FillResult(item.episode_id(), episode, outcome,
                           results->Mutable(static_cast<int>(i)));
    }
  });
  if (!caller.is_session()) {
    const int64_t now = NowNs();
    for (Slot* s : slots) s->last_used_ns.store(now, std::memory_order_relaxed);
  }
  env_steps_.fetch_add(n, std::memory_order_relaxed);
  return absl::OkStatus();
}

absl::Status EnvCore::Reset(const v1::ResetRequest& request, Caller& caller,
                            v1::ResetResponse* response) {
  const int n = request.episodes_size();
  if (n == 0) {
    return Invalid("episodes: empty batch (send one item per episode; episode_id 0 creates one)");
  }
  if (static_cast<uint32_t>(n) > config_.limits.max_batch) {
    return BatchTooLarge("episodes", n, config_.limits.max_batch);
  }
  thread_local ResetScratch scratch;
  auto& requests = scratch.requests;
  requests.resize(n);
  for (int i = 0; i < n; ++i) {
    absl::StatusOr<sim::EpisodeRequest> r =
        protocol::ToEpisodeRequest(request.episodes(i).options());
    if (!r.ok()) return protocol::PrefixField(Field("episodes", i, "options"), r.status());
    requests[i] = *std::move(r);
  }

  auto& slots = scratch.slots;
  slots.assign(n, nullptr);
  uint32_t new_count = 0;
  auto& ids = scratch.ids;
  ids.clear();
  for (int i = 0; i < n; ++i) {
    const EpisodeId id = request.episodes(i).episode_id();
    if (id == 0) {
      ++new_count;
      continue;
    }
    slots[i] = registry_.SlotFor(id);
    if (slots[i] == nullptr) {
      return NotFound(Field("episodes", i, "episode_id"), id, Lookup::kUnknown, caller,
                      config_.limits.idle_expiry_s);
    }
    ids.emplace_back(id, i);
  }
  if (ids.size() > 1) {
    const auto [dup, first] = FindDuplicate(ids);
    if (dup >= 0) {
      return DuplicateInBatch("episodes", dup, request.episodes(dup).episode_id(), first);
    }
  }
  if (caller.is_session() &&
      caller.episodes.size() + new_count > config_.limits.max_episodes_per_session) {
    return Exhausted("episodes: creating " + std::to_string(new_count) +
                     " episodes would exceed the per-session limit of " +
                     std::to_string(config_.limits.max_episodes_per_session) + " (" +
                     std::to_string(caller.episodes.size()) + " live on this stream)");
  }
  auto& fresh = scratch.fresh;
  fresh.clear();
  if (!registry_.Allocate(new_count, &fresh)) {
    return Exhausted("episodes: creating " + std::to_string(new_count) +
                     " episodes would exceed the server limit of " +
                     std::to_string(registry_.capacity()) + " (" +
                     std::to_string(registry_.live()) + " live)");
  }
  {
    size_t k = 0;
    for (int i = 0; i < n; ++i) {
      if (slots[i] == nullptr) slots[i] = fresh[k++];
    }
  }

  LockSet locks;
  scratch.lock_order.assign(slots.begin(), slots.end());
  locks.LockAll(scratch.lock_order);
  for (int i = 0; i < n; ++i) {
    const EpisodeId id = request.episodes(i).episode_id();
    if (id == 0) continue;
    const Lookup found = EpisodeRegistry::Check(*slots[i], id, caller.owner);
    if (found != Lookup::kLive) {
      locks.UnlockAll();
      registry_.Abandon(fresh);
      return NotFound(Field("episodes", i, "episode_id"), id, found, caller,
                      config_.limits.idle_expiry_s);
    }
  }

  auto& seeds = scratch.seeds;
  seeds.resize(n);
  for (int i = 0; i < n; ++i) seeds[i] = requests[i].seed ? *requests[i].seed : FreshSeed();
  auto* results = response->mutable_episodes();
  results->Reserve(n);
  for (int i = 0; i < n; ++i) results->Add();
  pool_.ParallelFor(n, config_.inline_batch, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      const sim::EpisodeConfig episode_config = ResolveEpisodeConfig(requests[i], seeds[i]);
      Slot& slot = *slots[i];
      slot.episode.Reset(episode_config);
      auto* r = results->Mutable(static_cast<int>(i));
      protocol::FillResult(slot.id(), slot.episode, sim::StepOutcome{}, r);
      r->set_seed(episode_config.seed);
      protocol::FillResolvedOptions(requests[i], episode_config, r->mutable_options());
    }
  });
  const int64_t now = NowNs();
  for (int i = 0; i < n; ++i) {
    Slot& slot = *slots[i];
    if (request.episodes(i).episode_id() == 0) {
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
    return BatchTooLarge("episode_ids", n, config_.limits.max_batch);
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
