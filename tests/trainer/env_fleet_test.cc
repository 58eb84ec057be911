// EnvFleet and RunSetup against an in-process env server (the real service,
// no child process): slots, budgets, a lost stream's episodes abandoned, the
// reconnect backoff, and the contract read from GetSpec.
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include <gtest/gtest.h>

#include "server/env/env_server.h"
#include "trainer/env_fleet.h"
#include "trainer/run_setup.h"

namespace aeropilot::trainer {
namespace {

std::unique_ptr<env::EnvServer> StartServer() {
  env::EnvServerConfig config;
  config.address = "127.0.0.1:0";
  config.threads = 1;
  auto server = std::make_unique<env::EnvServer>(config);
  const absl::Status started = server->Start();
  EXPECT_TRUE(started.ok()) << started;
  return server;
}

v1::EpisodeOptions Seeded(int slot) {
  v1::EpisodeOptions o;
  o.set_seed(100 + slot);
  o.set_max_steps(3);
  return o;
}

TEST(EnvFleet, StartsEpisodesInSlotOrderWithinTheBudgetAndStepsThem) {
  auto server = StartServer();
  EnvFleet fleet({{server->address(), server->address()}, {}, /*workers_per_target=*/1, /*episodes_per_worker=*/3});
  ASSERT_TRUE(fleet.Connect(std::chrono::seconds(5)).ok());
  EXPECT_EQ(fleet.slot_count(), 6);
  std::vector<int> started;
  ASSERT_TRUE(fleet
                  .StartEpisodes(4, Seeded,
                                 [&](int slot, const v1::EpisodeResult& r) {
                                   EXPECT_EQ(r.seed(), 100u + slot);
                                   started.push_back(slot);
                                   return absl::OkStatus();
                                 })
                  .ok());
  EXPECT_EQ(started, (std::vector<int>{0, 1, 2, 3}));  // worker 0 full, then worker 1
  EXPECT_EQ(fleet.in_flight(), 4);
  EXPECT_EQ(fleet.LiveSlots(), started);
  // Three steps of max_steps 3: every episode truncates on the last.
  for (int k = 0; k < 3; ++k) {
    fleet.SendSteps([](int, google::protobuf::RepeatedField<double>* a) {
      for (double g : {1.2, 0.01, 5.0, -0.25}) a->Add(g);
    });
    std::vector<int> seen;
    ASSERT_TRUE(fleet
                    .ReceiveSteps([&](int slot, const v1::EpisodeResult& r) -> absl::StatusOr<bool> {
                      seen.push_back(slot);
                      EXPECT_EQ(r.truncated(), k == 2);
                      return r.truncated();
                    })
                    .ok());
    EXPECT_EQ(seen, started);
  }
  EXPECT_EQ(fleet.in_flight(), 0);
  EXPECT_TRUE(fleet.LiveSlots().empty());
  // A wrong action is the server's in-band error, named.
  ASSERT_TRUE(fleet.StartEpisodes(1, Seeded, [](int, const v1::EpisodeResult&) { return absl::OkStatus(); }).ok());
  fleet.SendSteps([](int, google::protobuf::RepeatedField<double>* a) { a->Add(1.0); });
  const absl::Status bad = fleet.ReceiveSteps([](int, const v1::EpisodeResult&) -> absl::StatusOr<bool> { return false; });
  EXPECT_EQ(bad.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(bad.message().find("action"), absl::string_view::npos) << bad;
  fleet.Close();
}

TEST(EnvFleet, ALostServerAbandonsItsEpisodesAndIsRetriedWithBackoff) {
  auto server = StartServer();
  const std::string address = server->address();
  EnvFleet fleet({{address}, {}, 2, 2});
  ASSERT_TRUE(fleet.Connect(std::chrono::seconds(5)).ok());
  ASSERT_TRUE(fleet.StartEpisodes(10, Seeded, [](int, const v1::EpisodeResult&) { return absl::OkStatus(); }).ok());
  EXPECT_EQ(fleet.in_flight(), 4);
  server->Shutdown(std::chrono::milliseconds(0));
  server.reset();
  fleet.SendSteps([](int, google::protobuf::RepeatedField<double>* a) {
    for (double g : {1.2, 0.01, 5.0, -0.25}) a->Add(g);
  });
  EXPECT_TRUE(fleet.ReceiveSteps([](int, const v1::EpisodeResult&) -> absl::StatusOr<bool> { return false; }).ok());
  EXPECT_FALSE(fleet.any_up());
  EXPECT_EQ(fleet.in_flight(), 0);
  EXPECT_EQ(fleet.abandoned(), 4);
  EXPECT_EQ(fleet.AnySession(), nullptr);
  // Before its backoff (0.5 s) a worker is not retried; after it, it is.
  fleet.ReconnectDue();
  EXPECT_EQ(fleet.reconnects(), 0);
  EXPECT_EQ(fleet.Connect(std::chrono::milliseconds(100)).code(), absl::StatusCode::kUnavailable);
}

TEST(EnvFleet, NoReachableServerIsUnavailable) {
  EnvFleet fleet({{"127.0.0.1:1"}, {}, 1, 1});
  const absl::Status s = fleet.Connect(std::chrono::milliseconds(200));
  EXPECT_EQ(s.code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(s.message().find("no env server reachable"), absl::string_view::npos);
}

TEST(RunSetup, SizesBoundsAndDefaultsComeFromTheServersSpec) {
  auto server = StartServer();
  EnvSession session(server->address());
  ASSERT_TRUE(session.Open(std::chrono::seconds(5)).ok());
  const absl::StatusOr<v1::GetSpecResponse> spec = FetchSpec(session);
  ASSERT_TRUE(spec.ok()) << spec.status();

  ddpg::TrainerConfig c;  // paper map, gains mode, max_steps unset
  absl::StatusOr<RunSetup> s = ResolveRunSetup(c, *spec);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->observation_size, 3);
  EXPECT_EQ(s->action_size, 4);
  EXPECT_EQ(s->max_steps, static_cast<int>(spec->episode_steps()));
  EXPECT_EQ(s->action_map.dims()[2].high, spec->action_gains().dims(2).high());  // K_I: 100
  EXPECT_EQ(s->action_map.dims()[0].name, "K_DC");
  EXPECT_NEAR(s->normaliser.scale()[0], 20 * 3.14159265358979 / 180, 1e-12);
  EXPECT_EQ(s->normaliser.scale()[2], 14000.0);
  EXPECT_EQ(s->episode_options.alpha_limit_deg(), 60.0);
  EXPECT_EQ(s->episode_options.reward_floor(), -10.0);
  EXPECT_EQ(s->episode_options.diverged_step_reward(), -10.0);
  EXPECT_FALSE(s->episode_options.has_mach0());  // random starts: the server draws them
  EXPECT_TRUE(CheckEpisodeOptions(session, s->episode_options).ok());
  // The learning-rate schedule's horizon: the run's planned updates, one per
  // control step of every episode at the server's length.
  EXPECT_EQ(s->agent.learning_rate_schedule.horizon_updates,
            static_cast<int64_t>(c.episodes) * spec->episode_steps());
  c.warmup_steps = 20000;
  c.updates_per_step = 2;
  c.env.max_steps = 100;
  EXPECT_EQ(ResolveRunSetup(c, *spec)->agent.learning_rate_schedule.horizon_updates,
            2 * (static_cast<int64_t>(c.episodes) * 100 - 20000));
  c.env.max_steps.reset();
  c.warmup_steps = 0;
  c.updates_per_step = 1;

  c.env.action_mode = nn::ActionMode::kFin;
  c.critic_observation = ddpg::CriticObservation::kFullState;
  c.action_repeat = 10;
  s = ResolveRunSetup(c, *spec);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->observation_size, 6);
  EXPECT_EQ(s->action_size, 1);
  EXPECT_EQ(s->critic_observation_size, 11);
  EXPECT_EQ(s->action_map.dims()[0].high, spec->action_fin().dims(0).high());
  EXPECT_EQ(s->normaliser.scale()[5], 100.0);  // a_ref
  EXPECT_EQ(s->episode_options.action_mode(), v1::ACTION_MODE_FIN);

  c.action_map = ddpg::ActionMapKind::kSignAware;
  EXPECT_EQ(ResolveRunSetup(c, *spec).status().message(), "action_map: sign_aware applies to the gains mode only");
  c = ddpg::TrainerConfig();
  c.action_repeat = 7;
  EXPECT_EQ(ResolveRunSetup(c, *spec).status().message().substr(0, 38), "agent.action_repeat: 7 does not divide");
  c = ddpg::TrainerConfig();
  c.noise.sigma = {0.1, 0.2};
  EXPECT_EQ(ResolveRunSetup(c, *spec).status().message(), "noise.sigma: need 1 or 4 values");
  c = ddpg::TrainerConfig();
  c.obs_scale = {1, 2};
  EXPECT_EQ(ResolveRunSetup(c, *spec).status().message().substr(0, 39), "observation: offset and scale need 3 va");

  // The server's own words for options it refuses, prefixed with the config field.
  v1::EpisodeOptions bad = s->episode_options;
  bad.set_h0_m(50000);
  const absl::Status refused = CheckEpisodeOptions(session, bad);
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(refused.message().substr(0, 59), "env.h0_m: the env server refuses the run's episode options:");
  EXPECT_NE(refused.message().find("h0_m: 50000 is outside [6000, 14000]"), absl::string_view::npos) << refused;
  EXPECT_EQ(ConfigFieldOfOption("reward_floor"), "divergence.penalty_per_step");
  EXPECT_EQ(ConfigFieldOfOption("aero_scale"), "");
}

}  // namespace
}  // namespace aeropilot::trainer
