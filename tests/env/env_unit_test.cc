// Pieces of the env server without gRPC: episode registry (ids,
// generations, free list, limits, idle reaping), lock ordering, conversions.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <numeric>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "server/env/env_core.h"
#include "server/env/env_server.h"
#include "server/env/episode_registry.h"

namespace aeropilot::env {
namespace {

TEST(EnvRegistry, IdsEncodeSlotAndGeneration) {
  EpisodeRegistry r(1000);
  std::vector<Slot*> slots;
  ASSERT_TRUE(r.Allocate(3, &slots));
  EXPECT_EQ(r.live(), 3u);
  std::set<EpisodeId> ids;
  for (Slot* s : slots) {
    std::lock_guard<std::mutex> lock(s->mu);
    EpisodeRegistry::Publish(*s, 7, NowNs());
    ids.insert(s->id());
    EXPECT_EQ(r.SlotFor(s->id()), s);
    EXPECT_EQ(EpisodeRegistry::Check(*s, s->id(), 7), Lookup::kLive);
    EXPECT_EQ(EpisodeRegistry::Check(*s, s->id(), 8), Lookup::kOtherOwner);
  }
  EXPECT_EQ(ids.size(), 3u);
  EXPECT_EQ(*ids.begin(), 1u);  // first occupant of slot 0
  EXPECT_EQ(r.SlotFor(0), nullptr);
  EXPECT_EQ(r.SlotFor(1001), nullptr);
  EXPECT_EQ(r.SlotFor(500), nullptr);  // slab never allocated
  Slot* s0 = slots[0];
  const EpisodeId old_id = s0->id();
  {
    std::lock_guard<std::mutex> lock(s0->mu);
    r.Free(*s0, EndReason::kClosed);
    EXPECT_EQ(EpisodeRegistry::Check(*s0, old_id, 7), Lookup::kClosed);
  }
  EXPECT_EQ(r.live(), 2u);
  std::vector<Slot*> again;
  ASSERT_TRUE(r.Allocate(1, &again));
  ASSERT_EQ(again[0], s0);  // LIFO reuse
  {
    std::lock_guard<std::mutex> lock(s0->mu);
    EpisodeRegistry::Publish(*s0, 7, NowNs());
    EXPECT_NE(s0->id(), old_id);
    EXPECT_EQ(s0->id() & 0xffffffffu, old_id & 0xffffffffu);
    EXPECT_EQ(EpisodeRegistry::Check(*s0, old_id, 7), Lookup::kClosed);
    EXPECT_EQ(EpisodeRegistry::Check(*s0, s0->id(), 7), Lookup::kLive);
  }
}

TEST(EnvRegistry, CapacityIsAHardLimit) {
  EpisodeRegistry r(300);  // two slabs, the second partial
  std::vector<Slot*> slots;
  ASSERT_TRUE(r.Allocate(299, &slots));
  std::vector<Slot*> more;
  EXPECT_FALSE(r.Allocate(2, &more));
  EXPECT_TRUE(more.empty());
  ASSERT_TRUE(r.Allocate(1, &more));
  EXPECT_EQ(r.live(), 300u);
  EXPECT_FALSE(r.Allocate(1, &more));
  std::set<uint32_t> indices;
  for (Slot* s : slots) indices.insert(s->index);
  indices.insert(more[0]->index);
  EXPECT_EQ(indices.size(), 300u);
  EXPECT_EQ(*indices.rbegin(), 299u);  // never past the capacity
  r.Abandon(more);
  EXPECT_EQ(r.live(), 299u);
}

TEST(EnvRegistry, ReapIdleFreesOnlyIdleUnaryEpisodes) {
  EpisodeRegistry r(100);
  std::vector<Slot*> slots;
  ASSERT_TRUE(r.Allocate(3, &slots));
  const int64_t t0 = 1000;
  for (int i = 0; i < 3; ++i) {
    std::lock_guard<std::mutex> lock(slots[i]->mu);
    EpisodeRegistry::Publish(*slots[i], i == 2 ? 5 : kUnaryOwner, t0);
  }
  slots[1]->last_used_ns.store(t0 + 500);
  EXPECT_EQ(r.ReapIdle(t0 + 100), 1u);  // slot 0 only; slot 2 is a stream's
  EXPECT_EQ(r.live(), 2u);
  EXPECT_EQ(EpisodeRegistry::Check(*slots[0], 1, kUnaryOwner), Lookup::kExpired);
  // A busy (locked) slot is skipped.
  slots[1]->mu.lock();
  EXPECT_EQ(r.ReapIdle(t0 + 1000), 0u);
  slots[1]->mu.unlock();
  EXPECT_EQ(r.ReapIdle(t0 + 1000), 1u);
}

TEST(EnvLockSet, LocksEachSlotOnceInIndexOrderWithoutDeadlock) {
  EpisodeRegistry r(64);
  std::vector<Slot*> slots;
  ASSERT_TRUE(r.Allocate(64, &slots));
  std::atomic<int> rounds{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      std::vector<Slot*> mine(slots);
      for (int k = 0; k < 2000; ++k) {
        std::rotate(mine.begin(), mine.begin() + (k * 7 + t) % 64, mine.end());
        std::vector<Slot*> set(mine.begin(), mine.begin() + 10);
        set.push_back(set[0]);  // a duplicate is locked once
        LockSet locks;
        locks.LockAll(set);
        ++rounds;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(rounds.load(), 8000);
}

TEST(EnvConfig, AddressesAndLimitsAreValidated) {
  const auto parsed = [](const std::string& a) { return ParseAddress(a); };
  ASSERT_TRUE(parsed("127.0.0.1:0").ok());
  EXPECT_EQ(parsed("127.0.0.1:0")->host, "127.0.0.1");
  EXPECT_EQ(parsed("127.0.0.1:0")->port, 0);
  ASSERT_TRUE(parsed("[::1]:50051").ok());
  EXPECT_EQ(parsed("[::1]:50051")->host, "[::1]");
  EXPECT_EQ(parsed("[::1]:50051")->port, 50051);
  EXPECT_TRUE(parsed("localhost:8080").ok());
  for (const char* bad : {"127.0.0.1", ":50051", "127.0.0.1:70000", "127.0.0.1:abc", "::1:5"}) {
    const auto r = parsed(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(r.status().message(),
              "address: '" + std::string(bad) + "' is not HOST:PORT with a port in [0, 65535]");
  }
  EnvServerConfig c;
  EXPECT_TRUE(ValidateConfig(c).ok());
  c.limits.max_batch = 0;
  EXPECT_EQ(ValidateConfig(c).message(), "max-batch: must be >= 1");
  c = {};
  c.limits.idle_expiry_s = -1;
  EXPECT_EQ(ValidateConfig(c).message(), "idle-expiry-s: must be > 0 (inf: never)");
  c = {};
  c.limits.max_request_substeps = 0;
  EXPECT_EQ(ValidateConfig(c).message(), "max-request-substeps: must be >= 1");
  c = {};
  c.limits.session_idle_timeout_s = 0;
  EXPECT_EQ(ValidateConfig(c).message(), "session-idle-timeout-s: must be > 0 (inf: never)");
  c = {};
  c.limits.session_reclaim_idle_s = std::nan("");
  EXPECT_EQ(ValidateConfig(c).message(), "session-reclaim-idle-s: must be >= 0 (inf: never)");
  c = {};
  c.request_threads = 0;
  EXPECT_EQ(ValidateConfig(c).message(), "request-threads: must be >= 1");
  c = {};
  c.address = "unix:/run/aeropilot/env.sock";  // served by rpc::Listener, not HOST:PORT
  EXPECT_TRUE(ValidateConfig(c).ok()) << ValidateConfig(c);
  c = {};
  c.address = "nowhere";
  EnvServer server(c);
  const absl::Status refused = server.Start();
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(refused.message()).rfind("address: 'nowhere'", 0), 0u) << refused;
}


// EnvCore without gRPC under concurrent callers: streams creating, stepping,
// closing and ending; unary callers racing on shared episodes (steps, resets,
// closes); the reaper expiring idle ones. Meant for TSan/ASan builds too.
TEST(EnvCoreStress, ConcurrentCallersKeepTheRegistryConsistent) {
  EnvServerConfig config;
  config.threads = 2;
  config.inline_substeps = 20;  // make small batches use the scheduler too
  config.limits.max_episodes = 2000;
  config.limits.max_episodes_per_session = 300;
  config.limits.idle_expiry_s = 0.05;
  config.reaper_interval_s = 0.005;
  EnvCore core(config);
  std::atomic<int> unexpected{0};
  const auto ok_or = [&](const absl::Status& s, std::initializer_list<absl::StatusCode> allowed) {
    if (s.ok()) return true;
    for (auto c : allowed) {
      if (s.code() == c) return false;
    }
    ++unexpected;
    ADD_FAILURE() << s;
    return false;
  };
  const auto step_request = [](const std::vector<uint64_t>& ids) {
    v1::StepRequest r;
    for (uint64_t id : ids) {
      auto* s = r.add_steps();
      s->set_episode_id(id);
      for (double a : {1.2, 0.01, 5.0, -0.25}) s->add_action(a);
    }
    return r;
  };
  std::vector<std::thread> threads;
  for (int t = 0; t < 3; ++t) {  // Session-like callers
    threads.emplace_back([&, t] {
      for (int round = 0; round < 20; ++round) {
        Caller caller;
        core.OpenSession(&caller);
        v1::ResetRequest reset;
        for (int i = 0; i < 40; ++i) reset.add_episodes()->mutable_options()->set_max_steps(5);
        v1::ResetResponse rr;
        if (!ok_or(core.Reset(reset, caller, &rr), {absl::StatusCode::kResourceExhausted})) {
          core.EndSession(caller);
          continue;
        }
        std::vector<uint64_t> ids;
        for (const auto& e : rr.episodes()) ids.push_back(e.episode_id());
        for (int k = 0; k < 5; ++k) {
          v1::StepResponse sr;
          ok_or(core.Step(step_request(ids), caller, &sr), {});
        }
        v1::StepResponse done;
        ok_or(core.Step(step_request(ids), caller, &done),
              {absl::StatusCode::kFailedPrecondition});
        v1::CloseRequest close;
        for (size_t i = 0; i < ids.size(); i += 2) close.add_episode_ids(ids[i]);
        v1::CloseResponse cr;
        ok_or(core.Close(close, caller, &cr), {});
        if (cr.closed() != 20u) ++unexpected;
        if (round % 2 == t % 2) {
          core.EndSession(caller);  // frees the other 20
        } else {
          v1::CloseRequest rest;
          for (uint64_t id : ids) rest.add_episode_ids(id);
          ok_or(core.Close(rest, caller, &cr), {});
          core.EndSession(caller);
        }
      }
    });
  }
  // Unary callers sharing a pool of episodes: any of them may be stepped,
  // reset or closed by another, or expire, at any time.
  std::vector<uint64_t> shared;
  {
    v1::ResetRequest reset;
    for (int i = 0; i < 64; ++i) reset.add_episodes();
    v1::ResetResponse rr;
    ASSERT_TRUE(core.Reset(reset, core.unary_caller(), &rr).ok());
    for (const auto& e : rr.episodes()) shared.push_back(e.episode_id());
  }
  for (int t = 0; t < 3; ++t) {
    threads.emplace_back([&, t] {
      for (int k = 0; k < 300; ++k) {
        const uint64_t a = shared[(k * 7 + t) % shared.size()];
        const uint64_t b = shared[(k * 13 + 5 * t + 1) % shared.size()];
        std::vector<uint64_t> ids = {a};
        if (b != a) ids.push_back(b);
        v1::StepResponse sr;
        ok_or(core.Step(step_request(ids), core.unary_caller(), &sr),
              {absl::StatusCode::kNotFound, absl::StatusCode::kFailedPrecondition});
        if (k % 10 == t) {
          v1::ResetRequest re;
          re.add_episodes()->set_episode_id(a);
          v1::ResetResponse rr;
          ok_or(core.Reset(re, core.unary_caller(), &rr), {absl::StatusCode::kNotFound});
        }
        if (k % 50 == 49) {
          v1::CloseRequest c;
          c.add_episode_ids(b);
          v1::CloseResponse cr;
          ok_or(core.Close(c, core.unary_caller(), &cr), {});
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(unexpected.load(), 0);
  // Whatever is left of the shared episodes expires; the streams freed theirs.
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (core.live_episodes() > 0 && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(core.live_episodes(), 0u);
  v1::StatsResponse stats;
  core.Stats(&stats);
  EXPECT_EQ(stats.live_sessions(), 0u);
  EXPECT_GT(stats.env_steps(), 0u);
}

}  // namespace
}  // namespace aeropilot::env

namespace aeropilot::env {
namespace {

v1::StepRequest StepOfAll(const std::vector<uint64_t>& ids) {
  v1::StepRequest r;
  for (uint64_t id : ids) {
    auto* item = r.add_steps();
    item->set_episode_id(id);
    for (double g : {1.2, 0.01, 5.0, -0.25}) item->add_action(g);
  }
  return r;
}

// A caller that may defer (gRPC's threads) never waits for episodes a heavy
// request holds: its Step, Reset and Close come back deferred (for a
// runner), with nothing changed; a caller that may not defer waits and is served.
TEST(EnvCoreScheduling, BusyEpisodesDeferInsteadOfBlockingGrpcThreads) {
  EnvServerConfig config;
  config.threads = 1;
  EnvCore core(config);
  v1::ResetRequest reset;
  for (int i = 0; i < 512; ++i) {
    auto* o = reset.add_episodes()->mutable_options();
    o->set_substeps(1000);
    o->set_max_steps(100000);  // the light steps below never truncate it
  }
  v1::ResetResponse created;
  ASSERT_TRUE(core.Reset(reset, core.unary_caller(), &created).ok());
  std::vector<uint64_t> ids;
  for (const auto& e : created.episodes()) ids.push_back(e.episode_id());
  const uint32_t live = core.live_episodes();

  std::atomic<bool> heavy_done{false};
  std::thread heavy([&] {  // 512 x 1000 substeps: long enough to be seen busy
    for (int k = 0; k < 20 && !heavy_done; ++k) {
      v1::StepResponse r;
      EXPECT_TRUE(core.Step(StepOfAll(ids), core.unary_caller(), &r).ok());
    }
  });
  Caller grpc_thread;
  grpc_thread.work.may_defer = true;
  Caller other_stream;  // a stream naming episodes it does not own: Close skips them
  other_stream.owner = 999;
  other_stream.work.may_defer = true;
  bool step_deferred = false, reset_deferred = false, close_deferred = false;
  for (int k = 0; k < 100000 && !(step_deferred && reset_deferred && close_deferred); ++k) {
    v1::CloseRequest foreign;
    foreign.add_episode_ids(ids[11]);
    v1::CloseResponse fr;
    const absl::Status c = core.Close(foreign, other_stream, &fr);
    ASSERT_TRUE(c.ok() || IsDeferred(c)) << c;
    close_deferred |= IsDeferred(c);
    EXPECT_EQ(fr.closed(), 0u);
    v1::StepResponse r;
    const absl::Status s = core.Step(StepOfAll({ids[7]}), grpc_thread, &r);
    ASSERT_TRUE(s.ok() || IsDeferred(s)) << s;
    step_deferred |= IsDeferred(s);
    v1::ResetRequest again;
    again.add_episodes()->set_episode_id(ids[3]);
    again.add_episodes();  // and a new one: abandoned when deferred
    v1::ResetResponse rr;
    const absl::Status t = core.Reset(again, grpc_thread, &rr);
    ASSERT_TRUE(t.ok() || IsDeferred(t)) << t;
    reset_deferred |= IsDeferred(t);
    if (t.ok()) {
      v1::CloseRequest c;
      c.add_episode_ids(rr.episodes(1).episode_id());
      v1::CloseResponse cr;
      ASSERT_TRUE(core.Close(c, core.unary_caller(), &cr).ok());
    }
    EXPECT_EQ(core.live_episodes(), live);
  }
  heavy_done = true;
  heavy.join();
  EXPECT_TRUE(step_deferred);
  EXPECT_TRUE(reset_deferred);
  EXPECT_TRUE(close_deferred);
  v1::StepResponse r;
  EXPECT_TRUE(core.Step(StepOfAll({ids[7]}), core.unary_caller(), &r).ok());
}

}  // namespace
}  // namespace aeropilot::env
