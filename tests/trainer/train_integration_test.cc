// End to end against the real env server binary: a short training run, a
// resume, and a server that goes away mid-run.
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/trainer/env_server_process.h"
#include "trainer/ddpg/config.h"
#include "nn/policy.h"
#include "trainer/trainer.h"

namespace aeropilot::trainer {
namespace {

namespace fs = std::filesystem;

using EnvServer = EnvServerProcess;

// No progress line; plaintext; `resume` continues from dir/state.apck.
TrainerOptions Options(std::vector<std::string> targets, const fs::path& dir, bool resume = false) {
  TrainerOptions o;
  o.targets = std::move(targets);
  o.out_dir = dir.string();
  o.resume = resume;
  o.progress = false;
  return o;
}

ddpg::TrainerConfig SmallConfig(int episodes) {
  YAML::Node root = ddpg::LoadConfigFile(std::string(AEROPILOT_SOURCE_DIR) + "/trainer/configs/aeropilot.yaml");
  ddpg::SetConfigValue(root, "episodes", std::to_string(episodes));
  ddpg::SetConfigValue(root, "env.max_steps", "40");
  ddpg::SetConfigValue(root, "agent.warmup_steps", "64");
  ddpg::SetConfigValue(root, "agent.batch_size", "16");
  ddpg::SetConfigValue(root, "agent.critic_warmup_updates", "100");
  ddpg::SetConfigValue(root, "parallel.episodes_per_worker", "4");
  ddpg::SetConfigValue(root, "checkpoint.every_episodes", "8");
  ddpg::SetConfigValue(root, "checkpoint.snapshot_every_episodes", "8");
  return ddpg::ParseConfig(root);
}

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("aeropilot_train_test_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(dir);
  return dir;
}

int CsvRows(const fs::path& csv) {
  std::ifstream in(csv);
  int n = -1;  // header
  for (std::string line; std::getline(in, line);) ++n;
  return n;
}

nlohmann::json Summary(const fs::path& dir) {
  return nlohmann::json::parse(std::ifstream(dir / "summary.json"));
}

TEST(TrainIntegration, TrainsEndToEndAndWritesEveryOutput) {
  EnvServer server;
  ASSERT_FALSE(server.address().empty()) << "aeropilot-env-server did not start";
  const fs::path dir = FreshDir("e2e");
  const TrainResult r = Train(SmallConfig(16), Options({server.address()}, dir));
  EXPECT_EQ(r.reason, StopReason::kCompleted);
  EXPECT_EQ(r.episodes, 16);
  for (const char* f : {"config.yaml", "episodes.csv", "best_actor.apck", "final_actor.apck",
                        "state.apck", "summary.json", "actors/actor_8.apck"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  EXPECT_EQ(CsvRows(dir / "episodes.csv"), 16);
  const nlohmann::json s = Summary(dir);
  EXPECT_EQ(s["episodes"], 16);
  EXPECT_LE(s["env_steps"].get<int>(), 16 * 40);
  EXPECT_EQ(s["stop_reason"], "completed");
  EXPECT_GT(s["updates"].get<int>(), 0);
  // The checkpoints are loadable policies with the recipe's sign-aware map.
  const nn::Policy best = nn::Policy::Load((dir / "best_actor.apck").string()).value();
  const auto a = best.Act(std::vector<double>{0.0, 3.0, 10000.0});
  EXPECT_GT(a[0], 0.0);
  EXPECT_LT(a[3], 0.0);
  // The effective config parses back.
  EXPECT_EQ(ddpg::ParseConfig(ddpg::LoadConfigFile((dir / "config.yaml").string())).episodes, 16);
  fs::remove_all(dir);
}

TEST(TrainIntegration, SameSeedSameLayoutSameResult) {
  EnvServer server;
  ASSERT_FALSE(server.address().empty());
  const fs::path a = FreshDir("det_a"), b = FreshDir("det_b");
  Train(SmallConfig(8), Options({server.address()}, a));
  Train(SmallConfig(8), Options({server.address()}, b));
  const nn::Policy pa = nn::Policy::Load((a / "final_actor.apck").string()).value();
  const nn::Policy pb = nn::Policy::Load((b / "final_actor.apck").string()).value();
  EXPECT_TRUE(pa.actor().params().weights[1].isApprox(pb.actor().params().weights[1], 0.0f));
  EXPECT_EQ(Summary(a)["best_return"], Summary(b)["best_return"]);
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(TrainIntegration, ResumeContinuesFromTheSavedState) {
  EnvServer server;
  ASSERT_FALSE(server.address().empty());
  const fs::path dir = FreshDir("resume");
  Train(SmallConfig(8), Options({server.address()}, dir));
  const nlohmann::json first = Summary(dir);
  const nn::TensorArchive saved = nn::TensorArchive::Load((dir / "state.apck").string()).value();
  EXPECT_EQ(saved.metadata()["state"]["completed"], 8);
  const int updates_before = first["updates"].get<int>();
  const TrainResult r = Train(SmallConfig(16), Options({server.address()}, dir, true));
  EXPECT_EQ(r.episodes, 16);
  EXPECT_EQ(CsvRows(dir / "episodes.csv"), 16);
  const nlohmann::json second = Summary(dir);
  // Counters continue rather than restart, and the replay came back.
  EXPECT_GT(second["updates"].get<int>(), updates_before);
  EXPECT_GE(second["env_steps"].get<int>(), first["env_steps"].get<int>());
  const nn::TensorArchive after = nn::TensorArchive::Load((dir / "state.apck").string()).value();
  EXPECT_GT(after.Shape("replay/reward").value()[0], saved.Shape("replay/reward").value()[0]);
  fs::remove_all(dir);
}

TEST(TrainIntegration, StopsWithACheckpointWhenTheServerIsGone) {
  auto server = std::make_unique<EnvServer>();
  ASSERT_FALSE(server->address().empty());
  const fs::path dir = FreshDir("loss");
  ddpg::TrainerConfig c = SmallConfig(100000);
  c.server_loss_timeout_s = 1.0;
  std::thread killer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
    server->Stop(SIGKILL);
  });
  const TrainResult r = Train(c, Options({server->address()}, dir));
  killer.join();
  EXPECT_EQ(r.reason, StopReason::kServerLost);
  EXPECT_NE(r.message.find("no env server answered"), std::string::npos);
  EXPECT_TRUE(nn::Policy::Load((dir / "final_actor.apck").string()).ok());
  EXPECT_EQ(Summary(dir)["stop_reason"], "server_lost");
  fs::remove_all(dir);
}

TEST(TrainIntegration, SeveralTargetsShareTheWorkAndALostOneIsSurvived) {
  EnvServer a, b;
  ASSERT_FALSE(a.address().empty());
  ASSERT_FALSE(b.address().empty());
  const fs::path dir = FreshDir("two");
  ddpg::TrainerConfig c = SmallConfig(300);
  std::thread killer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    b.Stop(SIGKILL);
  });
  const TrainResult r = Train(c, Options({a.address(), b.address()}, dir));
  killer.join();
  EXPECT_EQ(r.reason, StopReason::kCompleted);
  EXPECT_EQ(r.episodes, 300);
  EXPECT_EQ(CsvRows(dir / "episodes.csv"), 300);
  const nlohmann::json s = Summary(dir);
  EXPECT_EQ(s["layout"]["episodes_per_worker"], 4);
  EXPECT_EQ(s["targets"].size(), 2u);
  EXPECT_EQ(s["reconnects"], 0);  // b never came back; a did all the rest
  fs::remove_all(dir);
}

TEST(TrainIntegration, ReconnectsWhenTheServerComesBack) {
  auto server = std::make_unique<EnvServer>();
  ASSERT_FALSE(server->address().empty());
  const std::string address = server->address();
  const fs::path dir = FreshDir("back");
  ddpg::TrainerConfig c = SmallConfig(400);
  c.server_loss_timeout_s = 30.0;
  std::thread restarter([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    server->Stop(SIGKILL);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    server = std::make_unique<EnvServer>(address);  // same port
  });
  const TrainResult r = Train(c, Options({address}, dir));
  restarter.join();
  EXPECT_EQ(r.reason, StopReason::kCompleted) << r.message;
  EXPECT_EQ(r.episodes, 400);
  EXPECT_GE(Summary(dir)["reconnects"].get<int>(), 1);
  fs::remove_all(dir);
}

TEST(TrainIntegration, NoServerIsAClearError) {
  const fs::path dir = FreshDir("none");
  try {
    Train(SmallConfig(4), Options({"127.0.0.1:1"}, dir));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no env server reachable"), std::string::npos);
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace aeropilot::trainer
