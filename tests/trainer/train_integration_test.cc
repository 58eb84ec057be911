// End to end against the real env server binary: a short training run, a
// resume, a server that goes away mid-run, the server's contract and
// divergence rule, the output-directory rules.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/env/server_process.h"
#include "trainer/ddpg/config.h"
#include "nn/policy.h"
#include "trainer/trainer.h"

namespace aeropilot::trainer {
namespace {

namespace fs = std::filesystem;

using EnvServer = std::unique_ptr<testing::ServerProcess>;
EnvServer StartServer() { return testing::ServerProcess::EnvServer(); }

// No progress line; plaintext.
TrainerOptions Options(std::vector<std::string> targets, const fs::path& dir,
                       StartMode start = StartMode::kFresh) {
  TrainerOptions o;
  o.targets = std::move(targets);
  o.out_dir = dir.string();
  o.start = start;
  o.progress = false;
  return o;
}

ddpg::TrainerConfig SmallConfig(int episodes, const std::vector<std::pair<std::string, std::string>>& more = {}) {
  YAML::Node root =
      ddpg::LoadConfigFile(std::string(AEROPILOT_SOURCE_DIR) + "/trainer/configs/aeropilot.yaml").value();
  std::vector<std::pair<std::string, std::string>> set = {
      {"episodes", std::to_string(episodes)}, {"env.max_steps", "40"},
      {"agent.warmup_steps", "64"},           {"agent.batch_size", "16"},
      {"agent.critic_warmup_updates", "100"}, {"parallel.episodes_per_worker", "4"},
      {"checkpoint.every_episodes", "8"},     {"checkpoint.snapshot_every_episodes", "8"}};
  set.insert(set.end(), more.begin(), more.end());
  for (const auto& [path, value] : set) EXPECT_TRUE(ddpg::SetConfigValue(root, path, value).ok()) << path;
  return ddpg::ParseConfig(root).value();
}

// Create + Run, the run's error as a failed test.
TrainResult Train(const ddpg::TrainerConfig& c, const TrainerOptions& o) {
  absl::StatusOr<std::unique_ptr<Trainer>> t = Trainer::Create(c, o);
  if (!t.ok()) {
    ADD_FAILURE() << t.status();
    return {};
  }
  absl::StatusOr<TrainResult> r = (*t)->Run();
  if (!r.ok()) {
    ADD_FAILURE() << r.status();
    return {};
  }
  return *r;
}

// Why Create refuses the run ("ok" if it does not).
std::string Refusal(const ddpg::TrainerConfig& c, const TrainerOptions& o, absl::StatusCode code) {
  absl::StatusOr<std::unique_ptr<Trainer>> t = Trainer::Create(c, o);
  if (t.ok()) return "ok";
  EXPECT_EQ(t.status().code(), code) << t.status();
  return std::string(t.status().message());
}

// The rows of episodes.csv as fields.
std::vector<std::vector<std::string>> CsvFields(const fs::path& csv) {
  std::ifstream in(csv);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream s(line);
    for (std::string x; std::getline(s, x, ',');) f.push_back(x);
    rows.push_back(f);
  }
  return rows;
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
  EnvServer server = StartServer();
  ASSERT_FALSE(server->address().empty()) << "aeropilot-env-server did not start";
  const fs::path dir = FreshDir("e2e");
  const TrainResult r = Train(SmallConfig(16), Options({server->address()}, dir));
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
  // Every actor checkpoint records the decision interval it was trained with.
  for (const char* f : {"best_actor.apck", "final_actor.apck", "state.apck", "actors/actor_8.apck"})
    EXPECT_EQ(nn::Policy::Load((dir / f).string()).value().decision_interval(), 10) << f;
  // The saved config parses back.
  EXPECT_EQ(ddpg::ParseConfig(ddpg::LoadConfigFile((dir / "config.yaml").string()).value())->episodes, 16);
  fs::remove_all(dir);
}

TEST(TrainIntegration, SameSeedSameLayoutSameResult) {
  EnvServer server = StartServer();
  ASSERT_FALSE(server->address().empty());
  const fs::path a = FreshDir("det_a"), b = FreshDir("det_b");
  Train(SmallConfig(8), Options({server->address()}, a));
  Train(SmallConfig(8), Options({server->address()}, b));
  const nn::Policy pa = nn::Policy::Load((a / "final_actor.apck").string()).value();
  const nn::Policy pb = nn::Policy::Load((b / "final_actor.apck").string()).value();
  EXPECT_TRUE(pa.actor().params().weights[1].isApprox(pb.actor().params().weights[1], 0.0f));
  EXPECT_EQ(Summary(a)["best_return"], Summary(b)["best_return"]);
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(TrainIntegration, ResumeContinuesFromTheSavedState) {
  EnvServer server = StartServer();
  ASSERT_FALSE(server->address().empty());
  const fs::path dir = FreshDir("resume");
  Train(SmallConfig(8), Options({server->address()}, dir));
  const nlohmann::json first = Summary(dir);
  const nn::TensorArchive saved = nn::TensorArchive::Load((dir / "state.apck").string()).value();
  EXPECT_EQ(saved.metadata()["state"]["completed"], 8);
  const int updates_before = first["updates"].get<int>();
  const TrainResult r = Train(SmallConfig(16), Options({server->address()}, dir, StartMode::kResume));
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

TEST(TrainIntegration, PrioritisedReplayResumesWithItsPriorities) {
  EnvServer server = StartServer();
  ASSERT_FALSE(server->address().empty());
  const fs::path dir = FreshDir("resume_per");
  auto config = [](int episodes) {
    ddpg::TrainerConfig c = SmallConfig(episodes);
    c.prioritised_replay.enabled = true;
    return c;
  };
  Train(config(8), Options({server->address()}, dir));
  const nn::TensorArchive saved = nn::TensorArchive::Load((dir / "state.apck").string()).value();
  const int64_t n = saved.Shape("replay/reward").value()[0];
  const std::vector<double> p = saved.F64("replay/priority", {n}).value();
  const double max_p = saved.F64("replay/max_priority", {1}).value()[0];
  // Updated transitions carry their own errors, not all the largest.
  EXPECT_GT(std::count_if(p.begin(), p.end(), [&](double v) { return v < max_p; }), 0);
  const TrainResult r = Train(config(16), Options({server->address()}, dir, StartMode::kResume));
  EXPECT_EQ(r.episodes, 16);
  const nn::TensorArchive after = nn::TensorArchive::Load((dir / "state.apck").string()).value();
  const int64_t m = after.Shape("replay/reward").value()[0];
  EXPECT_GT(m, n);
  EXPECT_EQ(after.F64("replay/priority", {m}).value().size(), static_cast<size_t>(m));
  fs::remove_all(dir);
}

TEST(TrainIntegration, StopsWithACheckpointWhenTheServerIsGone) {
  EnvServer server = StartServer();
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
  EnvServer a = StartServer(), b = StartServer();
  ASSERT_FALSE(a->address().empty());
  ASSERT_FALSE(b->address().empty());
  const fs::path dir = FreshDir("two");
  ddpg::TrainerConfig c = SmallConfig(300);
  std::thread killer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    b->Stop(SIGKILL);
  });
  const TrainResult r = Train(c, Options({a->address(), b->address()}, dir));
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
  EnvServer server = StartServer();
  ASSERT_FALSE(server->address().empty());
  const std::string address = server->address();
  const fs::path dir = FreshDir("back");
  ddpg::TrainerConfig c = SmallConfig(400);
  c.server_loss_timeout_s = 30.0;
  std::thread restarter([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    server->Stop(SIGKILL);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    server = testing::ServerProcess::EnvServer(address);  // same port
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
  EXPECT_NE(Refusal(SmallConfig(4), Options({"127.0.0.1:1"}, dir), absl::StatusCode::kUnavailable)
                .find("no env server reachable"),
            std::string::npos);
  fs::remove_all(dir);
}

TEST(TrainIntegration, AConfigTheServerRejectsIsRefusedInTheServersWords) {
  EnvServer server = StartServer();
  ASSERT_FALSE(server->address().empty());
  const fs::path dir = FreshDir("refused");
  const auto refusal = [&](const std::vector<std::pair<std::string, std::string>>& set) {
    return Refusal(SmallConfig(4, set), Options({server->address()}, dir), absl::StatusCode::kInvalidArgument);
  };
  // The sim's envelope, not a copy of it in the trainer.
  std::string m = refusal({{"env.initial", "fixed"}, {"env.mach0", "12"}});
  EXPECT_EQ(m.rfind("env.mach0: the env server refuses the run's episode options: ", 0), 0u) << m;
  EXPECT_NE(m.find("episodes[0].options.mach0: 12 is outside [2, 4]"), std::string::npos) << m;
  m = refusal({{"env.initial", "fixed"}, {"env.alpha0_deg", "45"}});
  EXPECT_EQ(m.rfind("env.alpha0_deg: ", 0), 0u) << m;
  EXPECT_NE(m.find("alpha0_deg: 45 is outside [-20, 20]"), std::string::npos) << m;
  m = refusal({{"divergence.penalty_per_step", "-5"}});
  EXPECT_EQ(m.rfind("divergence.penalty_per_step: ", 0), 0u) << m;
  EXPECT_NE(m.find("reward_floor: 5 is outside"), std::string::npos) << m;
  m = refusal({{"divergence.alpha_max_deg", "500"}});
  EXPECT_EQ(m.rfind("divergence.alpha_max_deg: ", 0), 0u) << m;
  m = refusal({{"env.substeps", "0"}});
  EXPECT_EQ(m.rfind("env.substeps: ", 0), 0u) << m;
  // Sizes come from the server's spaces.
  m = refusal({{"network.initial_gains", "[1, 2]"}});
  EXPECT_EQ(m, "network.initial_gains: need 4 values");
  m = refusal({{"action_map", "[{name: K_DC, low: 0.3, high: 5, scale: log}, {name: K_A, low: 0.0005, high: 0.05}, "
                              "{name: K_I, low: 0.5, high: 100}, {name: K_g, low: -2, high: -0.02}]"}});
  EXPECT_EQ(m.rfind("action_map[0] (K_DC): ", 0), 0u) << m;
  EXPECT_NE(m.find("reaches past the server's bounds of K_DC [-3.000000, 3.000000]"), std::string::npos) << m;
  EXPECT_FALSE(fs::exists(dir / "episodes.csv"));  // refused before training
  fs::remove_all(dir);
}

TEST(TrainIntegration, TheServersDivergenceRuleEndsEpisodes) {
  EnvServer server = StartServer();
  ASSERT_FALSE(server->address().empty());
  const fs::path dir = FreshDir("diverge");
  // |alpha| beyond 1 deg ends an episode: nearly every start (U[-20, 20] deg) at its first step.
  Train(SmallConfig(8, {{"divergence.alpha_max_deg", "1"}, {"divergence.penalty_per_step", "10"}}),
        Options({server->address()}, dir));
  const auto rows = CsvFields(dir / "episodes.csv");
  ASSERT_EQ(rows.size(), 8u);
  int diverged = 0;
  for (const auto& f : rows) {
    if (f[6] != "1") continue;
    ++diverged;
    const int steps = std::stoi(f[3]);
    const double ret = std::stod(f[1]);
    // Every step at least -10 (the floor), every step not flown -10.
    EXPECT_LE(ret, -10.0 * (40 - steps) + 1e-6);
    EXPECT_GE(ret, -10.0 * 40 - 1e-6);
  }
  EXPECT_GE(diverged, 6);
  EXPECT_EQ(Summary(dir)["episodes_diverged"], diverged);
  fs::remove_all(dir);
}

TEST(TrainIntegration, GaussianNoiseExploresDifferentlyFromOu) {
  EnvServer server = StartServer();
  ASSERT_FALSE(server->address().empty());
  const fs::path ou = FreshDir("ou"), gauss = FreshDir("gauss");
  Train(SmallConfig(8), Options({server->address()}, ou));
  Train(SmallConfig(8, {{"noise.type", "gaussian"}}), Options({server->address()}, gauss));
  const auto a = CsvFields(ou / "episodes.csv"), b = CsvFields(gauss / "episodes.csv");
  ASSERT_EQ(a.size(), 8u);
  ASSERT_EQ(b.size(), 8u);
  EXPECT_EQ(a[0][7], b[0][7]);  // same episode seeds
  EXPECT_NE(a[0][1], b[0][1]);  // other actions, other returns
  fs::remove_all(ou);
  fs::remove_all(gauss);
}

TEST(TrainIntegration, ANewRunRefusesANonEmptyOutUnlessForced) {
  EnvServer server = StartServer();
  ASSERT_FALSE(server->address().empty());
  const fs::path dir = FreshDir("force");
  Train(SmallConfig(8), Options({server->address()}, dir));
  ASSERT_TRUE(fs::exists(dir / "best_actor.apck"));
  std::ofstream(dir / "notes.txt") << "mine\n";
  const std::string m = Refusal(SmallConfig(4), Options({server->address()}, dir), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(m.rfind("--out: '" + dir.string() + "' is not empty", 0), 0u) << m;
  EXPECT_EQ(CsvFields(dir / "episodes.csv").size(), 8u);  // untouched
  // --force deletes the run outputs (not other files) and starts over.
  const TrainResult r = Train(SmallConfig(4), Options({server->address()}, dir, StartMode::kForce));
  EXPECT_EQ(r.episodes, 4);
  EXPECT_EQ(CsvFields(dir / "episodes.csv").size(), 4u);
  EXPECT_FALSE(fs::exists(dir / "actors/actor_8.apck"));
  EXPECT_TRUE(fs::exists(dir / "notes.txt"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace aeropilot::trainer
