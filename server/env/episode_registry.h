// Contiguous storage of live episodes (EnvPool style). sim::Episode objects
// sit in fixed-size slabs of slots, allocated as the live count grows and
// never moved or freed until the registry goes; a free list recycles slots.
//
// An episode id encodes its slot and the slot's generation:
//   id = generation << 32 | (slot + 1)
// so id -> slot is arithmetic (no map, no global lock), id 0 never names an
// episode, and a stale id (closed or expired episode whose slot was reused)
// is recognised by its generation.
//
// Locking: every slot has its own mutex guarding its fields and its episode.
// Batches lock the slots they touch in increasing slot order (LockSet), so
// concurrent batches cannot deadlock and the hot path never takes a global
// lock. The free-list mutex is taken only to allocate and free slots, never
// while a caller waits for a slot mutex.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "server/sim/episode.h"

namespace aeropilot::env {

using EpisodeId = uint64_t;
// Who may use an episode: kUnaryOwner for episodes of the unary RPCs (under
// an idle lease), else the id of the Session stream that created it.
using OwnerId = uint64_t;
inline constexpr OwnerId kUnaryOwner = 0;

// Why a slot's previous occupant ended (for NOT_FOUND messages).
enum class EndReason : uint8_t { kNone, kClosed, kExpired, kSessionEnded };

using Clock = std::chrono::steady_clock;

inline int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

struct alignas(64) Slot {
  std::mutex mu;
  // Guarded by mu.
  uint32_t index = 0;       // position in the registry (constant)
  uint32_t generation = 0;  // of the current (live) or next occupant
  bool live = false;
  EndReason last_end = EndReason::kNone;  // of occupant generation - 1
  OwnerId owner = kUnaryOwner;
  sim::Episode episode;
  // Read by the reaper without the lock as a hint (rechecked under it).
  std::atomic<bool> leased{false};  // live and owned by kUnaryOwner
  std::atomic<int64_t> last_used_ns{0};

  EpisodeId id() const { return (static_cast<uint64_t>(generation) << 32) | (index + 1); }
};

// What a lookup of (id, owner) found, under the slot's lock.
enum class Lookup { kLive, kUnknown, kClosed, kExpired, kSessionEnded, kOtherOwner };

class EpisodeRegistry {
 public:
  static constexpr uint32_t kSlabSize = 256;

  explicit EpisodeRegistry(uint32_t capacity);
  ~EpisodeRegistry();
  EpisodeRegistry(const EpisodeRegistry&) = delete;
  EpisodeRegistry& operator=(const EpisodeRegistry&) = delete;

  uint32_t capacity() const { return capacity_; }
  uint32_t live() const { return live_.load(std::memory_order_relaxed); }

  // The slot an id points to (nullptr if it cannot name any slot that was
  // ever allocated). Takes no lock; check the result with Check under the
  // slot's mutex.
  Slot* SlotFor(EpisodeId id) const;

  // Under slot.mu: is `id` the live occupant, and may `owner` use it?
  static Lookup Check(const Slot& slot, EpisodeId id, OwnerId owner);

  // Takes n free slots (unlocked, not live) for new episodes; false (and
  // nothing taken) if the live count would exceed the capacity.
  bool Allocate(uint32_t n, std::vector<Slot*>* out);
  // Gives back slots taken by Allocate that were never published.
  void Abandon(const std::vector<Slot*>& slots);
  // Under slot.mu, for a slot from Allocate: the episode is live for `owner`.
  static void Publish(Slot& slot, OwnerId owner, int64_t now_ns);
  // Under slot.mu, for a live slot: ends the episode and recycles the slot.
  void Free(Slot& slot, EndReason why);

  // Frees the live unary episodes idle since before cutoff_ns; returns how
  // many. Skips slots that are busy (in use means not idle).
  uint32_t ReapIdle(int64_t cutoff_ns);

 private:
  struct Slab;
  Slot* NewSlabLocked();  // under free_mu_; returns its first slot

  const uint32_t capacity_;
  std::unique_ptr<std::atomic<Slab*>[]> slabs_;  // capacity_/kSlabSize entries
  std::atomic<uint32_t> slab_count_{0};
  std::atomic<uint32_t> live_{0};
  std::mutex free_mu_;
  std::vector<Slot*> free_;  // LIFO; guarded by free_mu_
};

// Locks a set of slots in increasing slot order (the one global order) and
// unlocks them when it goes. Duplicates are locked once.
class LockSet {
 public:
  LockSet() = default;
  ~LockSet() { UnlockAll(); }
  LockSet(const LockSet&) = delete;
  LockSet& operator=(const LockSet&) = delete;

  // `slots` may hold duplicates and be in any order; it is sorted in place.
  // With wait false, takes the locks only if none is held elsewhere: false
  // (and nothing locked) if one is busy.
  bool LockAll(std::vector<Slot*>& slots, bool wait = true);
  void UnlockAll();

 private:
  std::vector<Slot*> locked_;
};

}  // namespace aeropilot::env
