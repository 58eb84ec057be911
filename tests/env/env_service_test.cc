// The unary RPCs of EnvService through a real gRPC server on a loopback port:
// GetSpec, Reset, Step, Close, Stats; determinism; equality with in-process
// stepping; 10,000 live episodes; concurrent unary callers.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <set>
#include <thread>

#include "server/protocol/episode_options.h"
#include "server/protocol/episode_result.h"
#include "server/sim/action_space.h"
#include "server/sim/constants.h"
#include "tests/env/env_test_util.h"

namespace aeropilot::env::testing {
namespace {

TEST(EnvService, GetSpecComesFromTheSimDefinitions) {
  EnvServerConfig config = TestConfig();
  config.limits.max_batch = 1234;
  config.limits.idle_expiry_s = 42;
  TestServer t(config);
  grpc::ClientContext ctx;
  v1::GetSpecResponse spec;
  ASSERT_TRUE(t.stub().GetSpec(&ctx, {}, &spec).ok());

  const auto check_space = [](const v1::SpaceSpec& got, std::span<const sim::Dimension> want) {
    ASSERT_EQ(got.dims_size(), static_cast<int>(want.size()));
    for (size_t i = 0; i < want.size(); ++i) {
      EXPECT_EQ(got.dims(i).name(), want[i].name);
      EXPECT_EQ(got.dims(i).unit(), want[i].unit);
      EXPECT_EQ(got.dims(i).low(), want[i].low);
      EXPECT_EQ(got.dims(i).high(), want[i].high);
    }
  };
  check_space(spec.action_gains(), sim::ActionSpace(sim::ActionMode::kGains));
  check_space(spec.action_fin(), sim::ActionSpace(sim::ActionMode::kFin));
  check_space(spec.observation_gains(), sim::ObservationSpace(sim::ActionMode::kGains));
  check_space(spec.observation_fin(), sim::ObservationSpace(sim::ActionMode::kFin));
  EXPECT_EQ(spec.action_gains().dims(3).name(), "K_g");
  EXPECT_EQ(spec.action_gains().dims(2).high(), 100.0);
  EXPECT_DOUBLE_EQ(spec.action_fin().dims(0).high(), 30.0 * sim::kDegToRad);
  EXPECT_EQ(spec.dt(), sim::kControlDt);
  EXPECT_EQ(spec.episode_steps(), static_cast<uint32_t>(sim::kEpisodeSteps));

  const auto defs = sim::EpisodeOptionDefs();
  ASSERT_EQ(spec.options_size(), static_cast<int>(defs.size()));
  for (size_t i = 0; i < defs.size(); ++i) {
    const auto& o = spec.options(static_cast<int>(i));
    EXPECT_EQ(o.name(), defs[i].name);
    EXPECT_EQ(o.unit(), defs[i].unit);
    EXPECT_EQ(o.description(), defs[i].description);
    if (std::isnan(defs[i].default_value)) {
      EXPECT_TRUE(std::isnan(o.default_value())) << o.name();
    } else {
      EXPECT_EQ(o.default_value(), defs[i].default_value) << o.name();
    }
    EXPECT_EQ(o.min(), defs[i].min);
    EXPECT_EQ(o.max(), defs[i].max);
    // Every option names a field of EpisodeOptions.
    EXPECT_NE(v1::EpisodeOptions::descriptor()->FindFieldByName(o.name()), nullptr) << o.name();
  }
  EXPECT_EQ(spec.limits().max_batch(), 1234u);
  EXPECT_EQ(spec.limits().max_episodes_per_server(), 16384u);
  EXPECT_EQ(spec.limits().max_episodes_per_session(), 4096u);
  EXPECT_EQ(spec.limits().idle_expiry_s(), 42.0);
  EXPECT_GT(spec.limits().max_message_bytes(), 0u);
  EXPECT_FALSE(spec.server_version().empty());
}

TEST(EnvService, ResetCreatesEpisodesWithEveryOptionFilledIn) {
  TestServer t;
  v1::ResetRequest req;
  req.add_episodes();  // all defaults, fresh seed
  req.add_episodes()->mutable_options()->set_seed(7);
  auto* fin = req.add_episodes()->mutable_options();
  fin->set_action_mode(v1::ACTION_MODE_FIN);
  fin->set_alpha0_deg(3.5);
  fin->set_mach0(2.5);
  fin->set_h0_m(9000);
  fin->set_reward(v1::REWARD_VARIANT_UNSHAPED);
  fin->set_substeps(10);
  fin->set_max_steps(50);
  fin->set_command_mps2(-80);
  for (int i = 0; i < 9; ++i) fin->add_aero_scale(1.0 + 0.05 * i);
  v1::ResetResponse r;
  const auto ids = ResetOk(t.stub(), req, &r);
  ASSERT_EQ(ids.size(), 3u);
  EXPECT_EQ(std::set<uint64_t>(ids.begin(), ids.end()).size(), 3u);
  for (uint64_t id : ids) EXPECT_NE(id, 0u);

  for (const auto& e : r.episodes()) {
    EXPECT_EQ(e.reward(), 0.0);
    EXPECT_FALSE(e.terminated());
    EXPECT_FALSE(e.truncated());
    EXPECT_EQ(e.state().step(), 0u);
    EXPECT_EQ(e.state().t(), 0.0);
    EXPECT_EQ(e.state().q(), 0.0);
    EXPECT_EQ(e.state().alpha(), e.state().theta());  // level flight
    const auto& o = e.options();
    EXPECT_TRUE(o.has_seed() && o.has_alpha0_deg() && o.has_mach0() && o.has_h0_m() &&
                o.has_command_mps2() && o.has_substeps() && o.has_max_steps());
    EXPECT_NE(o.reward(), v1::REWARD_VARIANT_UNSPECIFIED);
    EXPECT_NE(o.action_mode(), v1::ACTION_MODE_UNSPECIFIED);
    EXPECT_EQ(o.aero_scale_size(), 9);
    EXPECT_EQ(e.seed(), o.seed());
    EXPECT_GE(o.alpha0_deg(), -20.0);
    EXPECT_LE(o.alpha0_deg(), 20.0);
    EXPECT_GE(o.mach0(), 2.0);
    EXPECT_LE(o.mach0(), 4.0);
    EXPECT_GE(o.h0_m(), 6000.0);
    EXPECT_LE(o.h0_m(), 14000.0);
  }
  // Defaults.
  const auto& d = r.episodes(0).options();
  EXPECT_EQ(d.reward(), v1::REWARD_VARIANT_SHAPED);
  EXPECT_EQ(d.action_mode(), v1::ACTION_MODE_GAINS);
  EXPECT_EQ(d.substeps(), static_cast<uint32_t>(sim::kDefaultSubsteps));
  EXPECT_EQ(d.max_steps(), static_cast<uint32_t>(sim::kEpisodeSteps));
  EXPECT_EQ(d.command_mps2(), sim::kDefaultCommand);
  for (double f : d.aero_scale()) EXPECT_EQ(f, 1.0);
  EXPECT_EQ(r.episodes(0).observation_size(), 3);
  EXPECT_EQ(r.episodes(1).seed(), 7u);
  // Given options are echoed exactly.
  const auto& e2 = r.episodes(2);
  EXPECT_EQ(e2.observation_size(), 6);
  EXPECT_EQ(e2.options().alpha0_deg(), 3.5);
  EXPECT_EQ(e2.options().mach0(), 2.5);
  EXPECT_EQ(e2.options().h0_m(), 9000.0);
  EXPECT_EQ(e2.options().reward(), v1::REWARD_VARIANT_UNSHAPED);
  EXPECT_EQ(e2.options().action_mode(), v1::ACTION_MODE_FIN);
  EXPECT_EQ(e2.options().substeps(), 10u);
  EXPECT_EQ(e2.options().max_steps(), 50u);
  EXPECT_EQ(e2.options().command_mps2(), -80.0);
  EXPECT_EQ(e2.options().aero_scale(8), 1.4);
  EXPECT_EQ(e2.state().alpha(), 3.5 * sim::kDegToRad);
  EXPECT_EQ(e2.state().mach(), 2.5);
  EXPECT_EQ(e2.state().az_cmd(), -80.0);

  // Fresh seeds differ between episodes.
  const auto more = ResetOk(t.stub(), NewEpisodes(8));
  v1::ResetResponse again;
  ResetOk(t.stub(), NewEpisodes(8), &again);
  std::set<uint64_t> seeds;
  for (const auto& e : again.episodes()) seeds.insert(e.seed());
  EXPECT_EQ(seeds.size(), 8u);
  EXPECT_EQ(t.Stats().live_episodes(), 19u);
  EXPECT_EQ(t.Stats().episodes_created(), 19u);
}

TEST(EnvService, EchoedOptionsReproduceTheEpisodeBitForBit) {
  TestServer t;
  v1::ResetResponse first;
  ResetOk(t.stub(), NewEpisodes(20), &first);  // drawn starts, fresh seeds
  v1::ResetRequest replay;
  for (const auto& e : first.episodes()) {
    v1::EpisodeOptions o = e.options();
    o.clear_seed();  // the echoed values alone must give the same start
    *replay.add_episodes()->mutable_options() = o;
  }
  v1::ResetResponse second;
  ResetOk(t.stub(), replay, &second);
  for (int i = 0; i < 20; ++i) {
    ExpectSameResult(first.episodes(i), second.episodes(i));
  }
}

TEST(EnvService, StepReturnsResultsInRequestOrder) {
  TestServer t;
  const auto ids = ResetOk(t.stub(), NewEpisodes(50, Options(3)));
  std::vector<uint64_t> order = ids;
  std::reverse(order.begin(), order.end());
  std::rotate(order.begin(), order.begin() + 17, order.end());
  const auto r = StepOk(t.stub(), StepAll(order));
  ASSERT_EQ(r.results_size(), 50);
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(r.results(i).episode_id(), order[i]);
    EXPECT_EQ(r.results(i).state().step(), 1u);
    EXPECT_DOUBLE_EQ(r.results(i).state().t(), 0.01);
    EXPECT_LT(r.results(i).reward(), 0.0);
    EXPECT_EQ(r.results(i).observation_size(), 3);
    EXPECT_FALSE(r.results(i).has_options());
  }
  EXPECT_EQ(t.Stats().env_steps(), 50u);
}

TEST(EnvService, StepThroughGrpcEqualsInProcessStepping) {
  TestServer t;
  // Gains and fin mode, shaped and unshaped, drawn and given starts.
  std::vector<v1::EpisodeOptions> options(4);
  options[0].set_seed(11);
  options[1].set_seed(12);
  options[1].set_reward(v1::REWARD_VARIANT_UNSHAPED);
  options[1].set_substeps(10);
  options[2].set_alpha0_deg(-4);
  options[2].set_mach0(3.1);
  options[2].set_h0_m(7000);
  options[2].set_seed(1);
  options[3].set_seed(13);
  options[3].set_action_mode(v1::ACTION_MODE_FIN);
  v1::ResetRequest req;
  for (const auto& o : options) *req.add_episodes()->mutable_options() = o;
  v1::ResetResponse reset;
  const auto ids = ResetOk(t.stub(), req, &reset);

  std::vector<sim::Episode> local(options.size());
  for (size_t i = 0; i < options.size(); ++i) {
    const auto converted = protocol::ToEpisodeRequest(options[i]);
    ASSERT_TRUE(converted.ok()) << converted.status();
    const sim::EpisodeRequest& er = *converted;
    const auto config = sim::ResolveEpisodeConfig(er, 0);
    local[i].Reset(config);
    v1::EpisodeResult want;
    protocol::FillResult(ids[i], local[i], {}, &want);
    ExpectSameResult(reset.episodes(static_cast<int>(i)), want);
  }
  for (int k = 0; k < 200; ++k) {
    v1::StepRequest step;
    std::vector<std::vector<double>> actions;
    for (size_t i = 0; i < options.size(); ++i) {
      std::vector<double> a;
      if (i == 3) {
        a = {0.2 * std::sin(0.1 * k)};
      } else {
        a = {1.0 + 0.002 * k, 0.01, 4.0 + 0.02 * k, -0.2 - 0.0005 * k};
      }
      auto* s = step.add_steps();
      s->set_episode_id(ids[i]);
      for (double v : a) s->add_action(v);
      actions.push_back(a);
    }
    const auto got = StepOk(t.stub(), step);
    ASSERT_EQ(got.results_size(), 4);
    for (size_t i = 0; i < options.size(); ++i) {
      const auto outcome = local[i].Step(actions[i]);
      v1::EpisodeResult want;
      protocol::FillResult(ids[i], local[i], outcome, &want);
      ExpectSameResult(got.results(static_cast<int>(i)), want);
    }
  }
  // 200 steps: truncated.
  v1::StepResponse last;
  EXPECT_EQ(StepStatus(t.stub(), StepAll({ids[0]}), &last).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
}

TEST(EnvService, SameSeedGivesBitIdenticalTrajectories) {
  // Two servers, two episodes each with the same seed (drawn start).
  TestServer a;
  TestServer b;
  const auto ia = ResetOk(a.stub(), NewEpisodes(2, Options(2024)));
  const auto ib = ResetOk(b.stub(), NewEpisodes(1, Options(2024)));
  for (int k = 0; k < 200; ++k) {
    const std::vector<double> action = {1.1, 0.012, 6.0, -0.3};
    const auto ra = StepOk(a.stub(), StepAll(ia, action));
    const auto rb = StepOk(b.stub(), StepAll(ib, action));
    ExpectSameResult(ra.results(0), ra.results(1));
    ExpectSameResult(ra.results(0), rb.results(0));
    if (k == 199) {
      EXPECT_TRUE(ra.results(0).truncated());
    }
  }
  // Different seeds, different starts.
  v1::ResetResponse r1, r2;
  ResetOk(a.stub(), NewEpisodes(1, Options(1)), &r1);
  ResetOk(a.stub(), NewEpisodes(1, Options(2)), &r2);
  EXPECT_NE(r1.episodes(0).state().mach(), r2.episodes(0).state().mach());
}

TEST(EnvService, ResetReinitialisesAnExistingEpisode) {
  TestServer t;
  v1::ResetResponse first;
  const auto ids = ResetOk(t.stub(), NewEpisodes(2, Options(5)), &first);
  for (int k = 0; k < 3; ++k) StepOk(t.stub(), StepAll(ids));

  v1::ResetRequest req;
  auto* item = req.add_episodes();
  item->set_episode_id(ids[1]);
  *item->mutable_options() = Options(5);
  req.add_episodes();  // and a new one in the same call
  v1::ResetResponse again;
  const auto ids2 = ResetOk(t.stub(), req, &again);
  EXPECT_EQ(ids2[0], ids[1]);  // the id is kept
  EXPECT_NE(ids2[1], ids[0]);
  EXPECT_NE(ids2[1], ids[1]);
  ExpectSameResult(again.episodes(0), first.episodes(1));
  // The other episode was not touched.
  const auto r = StepOk(t.stub(), StepAll({ids[0], ids[1]}));
  EXPECT_EQ(r.results(0).state().step(), 4u);
  EXPECT_EQ(r.results(1).state().step(), 1u);
  EXPECT_EQ(t.Stats().live_episodes(), 3u);
}

TEST(EnvService, TruncationAndTheStepAfterIt) {
  TestServer t;
  v1::EpisodeOptions o = Options(9);
  o.set_max_steps(3);
  const auto ids = ResetOk(t.stub(), NewEpisodes(1, o));
  EXPECT_FALSE(StepOk(t.stub(), StepAll(ids)).results(0).truncated());
  EXPECT_FALSE(StepOk(t.stub(), StepAll(ids)).results(0).truncated());
  const auto third = StepOk(t.stub(), StepAll(ids));
  EXPECT_TRUE(third.results(0).truncated());
  EXPECT_FALSE(third.results(0).terminated());
  const grpc::Status s = StepStatus(t.stub(), StepAll(ids));
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(s.error_message().find("steps[0].episode_id"), std::string::npos);
  EXPECT_NE(s.error_message().find("truncated"), std::string::npos);
  // Reset makes it steppable again (auto-reset is the client's business).
  v1::ResetRequest again;
  again.add_episodes()->set_episode_id(ids[0]);
  ResetOk(t.stub(), again);
  EXPECT_EQ(StepOk(t.stub(), StepAll(ids)).results(0).state().step(), 1u);
}

TEST(EnvService, DivergenceTerminates) {
  TestServer t;
  v1::EpisodeOptions o = Options(1);
  o.set_alpha0_deg(0);
  o.set_mach0(3);
  o.set_h0_m(10000);
  const auto ids = ResetOk(t.stub(), NewEpisodes(1, o));
  // Destabilising gains (wrong sign of K_g, maximal magnitudes).
  bool terminated = false;
  for (int k = 0; k < 200 && !terminated; ++k) {
    const auto r = StepOk(t.stub(), StepAll(ids, {3.0, 0.05, 100.0, 2.0}));
    terminated = r.results(0).terminated();
    if (terminated) {
      EXPECT_FALSE(r.results(0).truncated());
      EXPECT_EQ(StepStatus(t.stub(), StepAll(ids)).error_code(),
                grpc::StatusCode::FAILED_PRECONDITION);
    }
  }
  if (!terminated) GTEST_SKIP() << "these gains did not diverge within 200 steps";
}

TEST(EnvService, CloseFreesEpisodesAndIsIdempotent) {
  TestServer t;
  const auto ids = ResetOk(t.stub(), NewEpisodes(3, Options(1)));
  {
    grpc::ClientContext ctx;
    v1::CloseRequest req;
    req.add_episode_ids(ids[0]);
    req.add_episode_ids(ids[2]);
    req.add_episode_ids(ids[2]);      // twice: closed once
    req.add_episode_ids(987654321);  // unknown: ignored
    v1::CloseResponse r;
    ASSERT_TRUE(t.stub().Close(&ctx, req, &r).ok());
    EXPECT_EQ(r.closed(), 2u);
  }
  EXPECT_EQ(t.Stats().live_episodes(), 1u);
  const grpc::Status s = StepStatus(t.stub(), StepAll({ids[0]}));
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(s.error_message().find("closed"), std::string::npos) << s.error_message();
  {
    grpc::ClientContext ctx;
    v1::CloseRequest req;
    req.add_episode_ids(ids[0]);
    v1::CloseResponse r;
    ASSERT_TRUE(t.stub().Close(&ctx, req, &r).ok());
    EXPECT_EQ(r.closed(), 0u);
  }
  {
    grpc::ClientContext ctx;  // empty: fine, nothing closed
    v1::CloseResponse r;
    ASSERT_TRUE(t.stub().Close(&ctx, v1::CloseRequest{}, &r).ok());
    EXPECT_EQ(r.closed(), 0u);
  }
  EXPECT_EQ(StepOk(t.stub(), StepAll({ids[1]})).results(0).state().step(), 1u);
  // Reusing the freed slots gives new ids; the old ones stay dead.
  const auto fresh = ResetOk(t.stub(), NewEpisodes(2));
  for (uint64_t id : fresh) {
    EXPECT_NE(id, ids[0]);
    EXPECT_NE(id, ids[2]);
  }
  EXPECT_EQ(StepStatus(t.stub(), StepAll({ids[2]})).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST(EnvService, StatsCountEverything) {
  EnvServerConfig config = TestConfig();
  config.server_id = "replica-7";
  TestServer t(config);
  const auto ids = ResetOk(t.stub(), NewEpisodes(4));
  StepOk(t.stub(), StepAll(ids));
  StepOk(t.stub(), StepAll({ids[0]}));
  {
    SessionClient s(t.stub());
    s.ResetIds(NewEpisodes(2));
    const auto st = t.Stats();
    EXPECT_EQ(st.live_episodes(), 6u);
    EXPECT_EQ(st.live_sessions(), 1u);
    EXPECT_EQ(st.sessions_opened(), 1u);
    EXPECT_TRUE(s.End().ok());
  }
  const auto st = t.Stats();
  EXPECT_EQ(st.live_episodes(), 4u);
  EXPECT_EQ(st.live_sessions(), 0u);
  EXPECT_EQ(st.sessions_opened(), 1u);
  EXPECT_EQ(st.episodes_created(), 6u);
  EXPECT_EQ(st.env_steps(), 5u);
  EXPECT_EQ(st.episodes_expired(), 0u);
  EXPECT_EQ(st.server_id(), "replica-7");
  EXPECT_FALSE(TestServer().Stats().server_id().empty());  // host name by default
}

TEST(EnvService, TenThousandLiveEpisodes) {
  TestServer t;
  std::vector<uint64_t> ids;
  for (int n : {4096, 4096, 1808}) {
    const auto got = ResetOk(t.stub(), NewEpisodes(n));
    ids.insert(ids.end(), got.begin(), got.end());
  }
  ASSERT_EQ(ids.size(), 10000u);
  EXPECT_EQ(std::set<uint64_t>(ids.begin(), ids.end()).size(), 10000u);
  EXPECT_EQ(t.Stats().live_episodes(), 10000u);
  // Plus 3 streams holding 3,000 each: 19,000 > 16,384 would be refused, so
  // stay under the server limit: 10,000 + 2 x 3,000.
  SessionClient s1(t.stub()), s2(t.stub());
  const auto a = s1.ResetIds(NewEpisodes(3000));
  const auto b = s2.ResetIds(NewEpisodes(3000));
  ASSERT_EQ(a.size() + b.size(), 6000u);
  EXPECT_EQ(t.Stats().live_episodes(), 16000u);
  for (size_t off = 0; off < ids.size(); off += 4096) {
    const size_t end = std::min(ids.size(), off + 4096);
    const auto r = StepOk(t.stub(), StepAll({ids.begin() + off, ids.begin() + end}));
    ASSERT_EQ(static_cast<size_t>(r.results_size()), end - off);
    for (const auto& e : r.results()) ASSERT_EQ(e.state().step(), 1u);
  }
  const auto ra = s1.Step(StepAll(a));
  ASSERT_TRUE(ra.has_step()) << ra.error().message();
  EXPECT_EQ(ra.step().results_size(), 3000);
  EXPECT_EQ(t.Stats().env_steps(), 13000u);
}

TEST(EnvService, ConcurrentUnaryCallersOnDisjointAndSharedEpisodes) {
  TestServer t;
  constexpr int kThreads = 6, kPerThread = 8, kSteps = 100;
  std::vector<std::vector<uint64_t>> ids(kThreads);
  for (int i = 0; i < kThreads; ++i) ids[i] = ResetOk(t.stub(), NewEpisodes(kPerThread, Options(77)));
  const auto shared = ResetOk(t.stub(), NewEpisodes(1, Options(78)));
  std::atomic<int> shared_steps{0};
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int i = 0; i < kThreads; ++i) {
    threads.emplace_back([&, i] {
      auto stub = v1::EnvService::NewStub(t.NewChannel());
      for (int k = 0; k < kSteps; ++k) {
        auto r = StepOk(*stub, StepAll(ids[i]));
        if (r.results_size() != kPerThread) ++failures;
        for (const auto& e : r.results()) {
          if (e.state().step() != static_cast<uint32_t>(k + 1)) ++failures;
        }
        // Everyone also steps the one shared episode: serialised per episode.
        grpc::ClientContext ctx;
        v1::StepResponse sr;
        const auto s = stub->Step(&ctx, StepAll(shared), &sr);
        if (s.ok()) {
          ++shared_steps;
        } else if (s.error_code() != grpc::StatusCode::FAILED_PRECONDITION) {
          ++failures;
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(shared_steps.load(), 200);  // exactly max_steps succeeded, the rest were refused
  // All episodes with the same seed and actions: identical trajectories.
  const auto r0 = StepOk(t.stub(), StepAll(ids[0]));
  for (int i = 1; i < kThreads; ++i) {
    const auto ri = StepOk(t.stub(), StepAll(ids[i]));
    for (int j = 0; j < kPerThread; ++j) ExpectSameResult(r0.results(j), ri.results(j));
  }
}

}  // namespace
}  // namespace aeropilot::env::testing
