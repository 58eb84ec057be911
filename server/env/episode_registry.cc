#include "server/env/episode_registry.h"

#include <algorithm>

namespace aeropilot::env {

struct EpisodeRegistry::Slab {
  Slot slots[kSlabSize];
};

EpisodeRegistry::EpisodeRegistry(uint32_t capacity)
    : capacity_(capacity),
      slabs_(new std::atomic<Slab*>[(capacity + kSlabSize - 1) / kSlabSize]) {
  const uint32_t n = (capacity_ + kSlabSize - 1) / kSlabSize;
  for (uint32_t i = 0; i < n; ++i) slabs_[i].store(nullptr, std::memory_order_relaxed);
}

EpisodeRegistry::~EpisodeRegistry() {
  const uint32_t n = slab_count_.load();
  for (uint32_t i = 0; i < n; ++i) delete slabs_[i].load();
}

Slot* EpisodeRegistry::SlotFor(EpisodeId id) const {
  const uint32_t low = static_cast<uint32_t>(id & 0xffffffffu);
  if (low == 0 || low > capacity_) return nullptr;
  const uint32_t index = low - 1;
  Slab* slab = slabs_[index / kSlabSize].load(std::memory_order_acquire);
  if (slab == nullptr) return nullptr;
  return &slab->slots[index % kSlabSize];
}

Lookup EpisodeRegistry::Check(const Slot& slot, EpisodeId id, OwnerId owner) {
  const uint32_t generation = static_cast<uint32_t>(id >> 32);
  if (slot.live && slot.generation == generation) {
    return slot.owner == owner ? Lookup::kLive : Lookup::kOtherOwner;
  }
  // last_end tells how occupant generation - 1 ended (live or not now).
  if (slot.generation != 0 && generation == slot.generation - 1) {
    switch (slot.last_end) {
      case EndReason::kClosed: return Lookup::kClosed;
      case EndReason::kExpired: return Lookup::kExpired;
      case EndReason::kSessionEnded: return Lookup::kSessionEnded;
      case EndReason::kNone: break;
    }
  }
  return Lookup::kUnknown;
}

Slot* EpisodeRegistry::NewSlabLocked() {
  const uint32_t s = slab_count_.load(std::memory_order_relaxed);
  auto* slab = new Slab;
  for (uint32_t i = 0; i < kSlabSize; ++i) slab->slots[i].index = s * kSlabSize + i;
  slabs_[s].store(slab, std::memory_order_release);
  slab_count_.store(s + 1, std::memory_order_release);
  // Slots past the capacity (last, partial slab) are never handed out.
  const uint32_t usable = std::min(kSlabSize, capacity_ - s * kSlabSize);
  // LIFO: push in reverse so the lowest index comes out first.
  for (uint32_t i = usable; i-- > 1;) free_.push_back(&slab->slots[i]);
  return &slab->slots[0];
}

bool EpisodeRegistry::Allocate(uint32_t n, std::vector<Slot*>* out) {
  if (n == 0) return true;
  uint32_t live = live_.load(std::memory_order_relaxed);
  do {
    if (n > capacity_ || live > capacity_ - n) return false;
  } while (!live_.compare_exchange_weak(live, live + n, std::memory_order_relaxed));
  std::lock_guard<std::mutex> lock(free_mu_);
  for (uint32_t i = 0; i < n; ++i) {
    if (free_.empty()) {
      out->push_back(NewSlabLocked());
    } else {
      out->push_back(free_.back());
      free_.pop_back();
    }
  }
  return true;
}

void EpisodeRegistry::Abandon(const std::vector<Slot*>& slots) {
  if (slots.empty()) return;
  {
    std::lock_guard<std::mutex> lock(free_mu_);
    for (auto it = slots.rbegin(); it != slots.rend(); ++it) free_.push_back(*it);
  }
  live_.fetch_sub(static_cast<uint32_t>(slots.size()), std::memory_order_relaxed);
}

void EpisodeRegistry::Publish(Slot& slot, OwnerId owner, int64_t now_ns) {
  slot.live = true;
  slot.owner = owner;
  slot.last_used_ns.store(now_ns, std::memory_order_relaxed);
  slot.leased.store(owner == kUnaryOwner, std::memory_order_release);
}

void EpisodeRegistry::Free(Slot& slot, EndReason why) {
  slot.live = false;
  slot.leased.store(false, std::memory_order_relaxed);
  slot.last_end = why;
  ++slot.generation;
  {
    std::lock_guard<std::mutex> lock(free_mu_);
    free_.push_back(&slot);
  }
  live_.fetch_sub(1, std::memory_order_relaxed);
}

uint32_t EpisodeRegistry::ReapIdle(int64_t cutoff_ns) {
  uint32_t reaped = 0;
  const uint32_t slabs = slab_count_.load(std::memory_order_acquire);
  for (uint32_t s = 0; s < slabs; ++s) {
    Slab* slab = slabs_[s].load(std::memory_order_acquire);
    for (Slot& slot : slab->slots) {
      if (!slot.leased.load(std::memory_order_acquire)) continue;
      if (slot.last_used_ns.load(std::memory_order_relaxed) >= cutoff_ns) continue;
      std::unique_lock<std::mutex> lock(slot.mu, std::try_to_lock);
      if (!lock.owns_lock()) continue;
      if (!slot.live || slot.owner != kUnaryOwner ||
          slot.last_used_ns.load(std::memory_order_relaxed) >= cutoff_ns) {
        continue;
      }
      Free(slot, EndReason::kExpired);
      ++reaped;
    }
  }
  return reaped;
}

bool LockSet::LockAll(std::vector<Slot*>& slots, bool wait) {
  std::sort(slots.begin(), slots.end(),
            [](const Slot* a, const Slot* b) { return a->index < b->index; });
  locked_.reserve(locked_.size() + slots.size());
  const Slot* previous = nullptr;
  for (Slot* s : slots) {
    if (s == previous) continue;
    if (wait) {
      s->mu.lock();
    } else if (!s->mu.try_lock()) {
      UnlockAll();
      return false;
    }
    locked_.push_back(s);
    previous = s;
  }
  return true;
}

void LockSet::UnlockAll() {
  for (auto it = locked_.rbegin(); it != locked_.rend(); ++it) (*it)->mu.unlock();
  locked_.clear();
}

}  // namespace aeropilot::env
