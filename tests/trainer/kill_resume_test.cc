// Crash consistency of aeropilot-train: the real binary is killed with
// SIGKILL at random moments (seeded, so a failure can be replayed), what is on
// disk is checked after every kill, and the run is resumed from it until it
// completes. Set AEROPILOT_KILL_SEED to try other moments.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/env/server_process.h"
#include "trainer/ddpg/config.h"
#include "nn/policy.h"
#include "nn/tensor_archive.h"

namespace aeropilot::trainer {
namespace {

namespace fs = std::filesystem;

constexpr int kEpisodes = 600;

// Starts the trainer; returns its pid.
pid_t StartTrainer(const std::vector<std::string>& args) {
  const std::string bin = std::string(AEROPILOT_BINARY_DIR) + "/bin/aeropilot-train";
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv{const_cast<char*>(bin.c_str())};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(bin.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

std::vector<std::string> FreshRunArgs(const std::string& target, const fs::path& dir,
                                      int episodes = kEpisodes) {
  return {"--config", std::string(AEROPILOT_SOURCE_DIR) + "/trainer/configs/aeropilot.yaml",
          "--target", target, "--out", dir.string(), "--quiet", "--log-level", "warn",
          "--episodes", std::to_string(episodes), "--max-steps", "40",
          "--batch-size", "16", "--critic-warmup-updates", "100", "--episodes-per-worker", "4",
          "--checkpoint-every", "4", "--set", "agent.warmup_steps=64",
          "--set", "checkpoint.snapshot_every_episodes=8"};
}

std::vector<std::string> ResumeArgs(const std::string& target, const fs::path& dir) {
  return {"--resume", dir.string(), "--target", target, "--quiet", "--log-level", "warn"};
}

// The complete rows of episodes.csv (a row torn by a kill is not complete).
std::vector<std::string> CompleteRows(const fs::path& csv) {
  std::ifstream in(csv);
  std::stringstream all;
  all << in.rdbuf();
  const std::string text = all.str();
  std::vector<std::string> rows;
  size_t start = text.find('\n');  // skip the header
  if (start == std::string::npos) return rows;
  for (size_t end; (end = text.find('\n', start + 1)) != std::string::npos; start = end)
    rows.push_back(text.substr(start + 1, end - start - 1));
  return rows;
}

int64_t EpisodeOf(const std::string& row) { return std::stoll(row.substr(0, row.find(','))); }

// What a kill may leave: only whole files under their final names, a state
// whose episodes all have their rows, a best actor that belongs to them.
// Returns the episodes the state counts (0 without a state).
int64_t CheckDisk(const fs::path& dir, int round) {
  SCOPED_TRACE("after kill " + std::to_string(round));
  for (const auto& d : {dir, dir / "actors"}) {
    if (!fs::exists(d)) continue;
    for (const auto& e : fs::directory_iterator(d)) {
      if (e.path().extension() == ".apck") {
        EXPECT_TRUE(nn::TensorArchive::Load(e.path().string()).ok()) << e.path();
      }
    }
  }
  if (fs::exists(dir / "config.yaml")) {
    const absl::StatusOr<YAML::Node> root = ddpg::LoadConfigFile((dir / "config.yaml").string());
    EXPECT_TRUE(root.ok() && ddpg::ParseConfig(*root).ok()) << root.status();
  }
  if (!fs::exists(dir / "state.apck")) return 0;
  const nn::TensorArchive state = nn::TensorArchive::Load((dir / "state.apck").string()).value();
  const int64_t completed = state.metadata()["state"]["completed"].get<int64_t>();
  const std::vector<std::string> rows = CompleteRows(dir / "episodes.csv");
  EXPECT_GE(static_cast<int64_t>(rows.size()), completed);
  for (int64_t i = 0; i < std::min<int64_t>(completed, rows.size()); ++i)
    EXPECT_EQ(EpisodeOf(rows[i]), i + 1) << "row " << i;
  return completed;
}

TEST(KillResume, SigkillAtRandomMomentsThenResumeCompletesTheRun) {
  const auto server = testing::ServerProcess::EnvServer();
  ASSERT_FALSE(server->address().empty()) << "aeropilot-env-server did not start";
  const fs::path dir = fs::temp_directory_path() / ("aeropilot_kill_resume_" + std::to_string(getpid()));
  fs::remove_all(dir);

  const char* seed_env = std::getenv("AEROPILOT_KILL_SEED");
  const unsigned seed = seed_env != nullptr ? static_cast<unsigned>(std::stoul(seed_env)) : 20261212u;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> delay_ms(30, 1000);
  std::printf("kill seed %u\n", seed);

  int64_t last_completed = 0, rounds_that_advanced = 0;
  bool finished_early = false;
  for (int round = 0; round < 8 && !finished_early; ++round) {
    const pid_t pid = StartTrainer(round == 0 ? FreshRunArgs(server->address(), dir)
                                              : ResumeArgs(server->address(), dir));
    ASSERT_GT(pid, 0);
    if (round == 0) {
      // The resumes read the run's config.yaml, which a run writes once it has
      // the server's contract: the first kill comes after that (on a loaded
      // machine start-up alone can take longer than the shortest delays).
      for (int i = 0; i < 1000 && !fs::exists(dir / "config.yaml"); ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    const int ms = delay_ms(rng);
    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    if (WIFEXITED(status)) {
      ASSERT_EQ(WEXITSTATUS(status), 0) << "the trainer failed before it was killed (round " << round << ")";
      finished_early = true;  // the run ended before the kill came
    }
    const int64_t completed = CheckDisk(dir, round);
    std::printf("round %d: killed after %d ms, state at episode %lld\n", round, ms,
                static_cast<long long>(completed));
    // Resuming never goes back past what a state already held.
    EXPECT_GE(completed, last_completed);
    if (completed > last_completed) ++rounds_that_advanced;
    last_completed = completed;
  }
  EXPECT_GE(rounds_that_advanced, 1) << "no kill came after a checkpoint: the test exercised nothing";

  // The last resume runs to the end.
  const pid_t pid = StartTrainer(ResumeArgs(server->address(), dir));
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);

  const nlohmann::json summary = nlohmann::json::parse(std::ifstream(dir / "summary.json"));
  EXPECT_EQ(summary["stop_reason"], "completed");
  EXPECT_EQ(summary["episodes"], kEpisodes);
  const std::vector<std::string> rows = CompleteRows(dir / "episodes.csv");
  ASSERT_EQ(static_cast<int>(rows.size()), kEpisodes);
  for (int i = 0; i < kEpisodes; ++i) EXPECT_EQ(EpisodeOf(rows[i]), i + 1) << "row " << i;
  // The best actor on disk is the summary's best, not one of an episode lost to a kill.
  const nn::Policy best = nn::Policy::Load((dir / "best_actor.apck").string()).value();
  EXPECT_EQ(best.info()["episode"], summary["best_episode"]);
  EXPECT_DOUBLE_EQ(best.info()["return"].get<double>(), summary["best_return"].get<double>());
  const nn::TensorArchive state = nn::TensorArchive::Load((dir / "state.apck").string()).value();
  EXPECT_EQ(state.metadata()["state"]["completed"], kEpisodes);
  EXPECT_TRUE(nn::Policy::Load((dir / "final_actor.apck").string()).ok());
  for (const auto& e : fs::recursive_directory_iterator(dir))
    EXPECT_NE(e.path().extension(), ".tmp") << "left behind: " << e.path();
  fs::remove_all(dir);
}

// A kill before the first checkpoint leaves no state: --resume starts over.
TEST(KillResume, ResumeWithoutAStateStartsOver) {
  const auto server = testing::ServerProcess::EnvServer();
  ASSERT_FALSE(server->address().empty());
  const fs::path dir = fs::temp_directory_path() / ("aeropilot_kill_nostate_" + std::to_string(getpid()));
  fs::remove_all(dir);
  const pid_t first = StartTrainer(FreshRunArgs(server->address(), dir, 12));
  int status = 0;
  waitpid(first, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  // What a kill before the first checkpoint leaves: config, a header, a best actor.
  fs::remove(dir / "state.apck");
  std::ofstream(dir / "state.apck.tmp") << "torn";
  const pid_t second = StartTrainer(ResumeArgs(server->address(), dir));
  waitpid(second, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(CompleteRows(dir / "episodes.csv").size(), 12u);
  EXPECT_FALSE(fs::exists(dir / "state.apck.tmp"));
  EXPECT_EQ(nn::TensorArchive::Load((dir / "state.apck").string()).value().metadata()["state"]["completed"], 12);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace aeropilot::trainer
