// RunLog (episodes.csv, progress line, summary.json) and RunState
// (state.apck) without a server.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "trainer/run_log.h"
#include "trainer/run_state.h"

namespace aeropilot::trainer {
namespace {

namespace fs = std::filesystem;

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("aeropilot_run_log_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

EpisodeRow Row(int64_t episode) {
  return {episode, -1.5 * episode, -2.0, 200, 0.25 * episode, 0.05, episode == 2, 1234, 3.5, 2.5, 9000, {1.0, 0.5}};
}

TEST(RunLog, WritesTheCsvAndKeepsOnlyTheStatesRowsOnResume) {
  const fs::path dir = FreshDir("csv");
  {
    absl::StatusOr<RunLog> log = RunLog::Open(dir.string(), {"K_DC", "K_A"}, std::nullopt, nullptr);
    ASSERT_TRUE(log.ok()) << log.status();
    for (int i = 1; i <= 3; ++i) ASSERT_TRUE(log->Append(Row(i)).ok());
  }
  EXPECT_EQ(Read(dir / "episodes.csv"),
            "episode,return,average,steps,wall_s,sigma,diverged,seed,alpha0_deg,mach0,h0_m,mean_K_DC,mean_K_A\n"
            "1,-1.5,-2,200,0.250,0.05,0,1234,3.5,2.5,9000,1,0.5\n"
            "2,-3,-2,200,0.500,0.05,1,1234,3.5,2.5,9000,1,0.5\n"
            "3,-4.5,-2,200,0.750,0.05,0,1234,3.5,2.5,9000,1,0.5\n");
  std::ofstream(dir / "episodes.csv", std::ios::app) << "4,-6,-2,2";  // a row torn by a kill
  {
    absl::StatusOr<RunLog> log = RunLog::Open(dir.string(), {"K_DC", "K_A"}, 2, nullptr);
    ASSERT_TRUE(log.ok()) << log.status();
    ASSERT_TRUE(log->Append(Row(3)).ok());
  }
  const std::string text = Read(dir / "episodes.csv");
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 4);  // header + 2 kept + 1 new
  EXPECT_EQ(text.find("4,-6"), std::string::npos);
  // A state that counts more rows than the file has is an error naming both.
  const absl::StatusOr<RunLog> short_file = RunLog::Open(dir.string(), {"K_DC", "K_A"}, 9, nullptr);
  EXPECT_EQ(short_file.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(short_file.status().message().find("holds 3 complete rows, the state counts 9 episodes"),
            absl::string_view::npos)
      << short_file.status();
  fs::remove_all(dir);
}

TEST(RunLog, ProgressLineAtMostOnceASecondAndTheSummary) {
  const fs::path dir = FreshDir("progress");
  std::FILE* out = std::tmpfile();
  absl::StatusOr<RunLog> log = RunLog::Open(dir.string(), {"delta_c"}, std::nullopt, out);
  ASSERT_TRUE(log.ok());
  log->Progress({2.0, 4000, 10, 16, 1000, 30, 200, -5.0, -0.5, 0.05}, false);
  log->Progress({2.5, 5000, 12, 16, 1000, 30, 200, -4.0, -0.5, 0.05}, false);  // within a second: skipped
  log->Progress({3.0, 6000, 14, 16, 1000, 30, 200, std::nullopt, std::nullopt, 0.05}, true);
  std::rewind(out);
  char buf[4096] = {};
  const size_t n = std::fread(buf, 1, sizeof buf - 1, out);
  std::fclose(out);
  EXPECT_EQ(std::string(buf, n),
            "episode 10/1000 | avg(30) -5 | best -0.5 | 2000 steps/s | sigma 0.05 | ETA 98 s\n"
            "episode 14/1000 | avg(30) 0 | best 0 | 2000 steps/s | sigma 0.05 | ETA 98 s\n");
  ASSERT_TRUE(log->WriteSummary({{"episodes", 14}}).ok());
  EXPECT_EQ(nlohmann::json::parse(Read(dir / "summary.json"))["episodes"], 14);
  fs::remove_all(dir);
}

ddpg::AgentOptions SmallAgent() {
  ddpg::AgentOptions a;
  a.obs_size = 3;
  a.critic_obs_size = 3;
  a.action_size = 2;
  a.actor_hidden = {8};
  a.critic_hidden = {8};
  return a;
}

nn::Policy PolicyOf(const ddpg::Agent& agent) {
  return nn::Policy::Create(nn::ObservationNormaliser::Identity(3), agent.actor(),
                            nn::ActionMap::Create({{"a", -1, 1}, {"b", 0, 2}}).value(), nn::ActionMode::kGains, 5)
      .value();
}

TEST(RunState, SavesAndRestoresEverythingAResumeNeeds) {
  const fs::path dir = FreshDir("state");
  const std::string path = (dir / "state.apck").string();
  ddpg::Agent agent(SmallAgent(), 1);
  ddpg::ReplayBuffer replay(10, 3, 3, 2);
  const float obs[3] = {1, 2, 3}, u[2] = {0.5f, -0.5f};
  for (int i = 0; i < 4; ++i) replay.Add(obs, obs, u, -1.0f * i, 0.9f, obs, obs, i == 3);
  std::mt19937_64 rng(77);
  rng.discard(5);
  RunProgress p;
  p.completed = 12;
  p.next_index = 20;
  p.env_steps = 2400;
  p.updates_done = 2000;
  p.diverged = 2;
  p.abandoned = 1;
  p.best_return = -0.75;
  p.best_episode = 9;
  p.best_info = {{"episode", 9}};
  p.best_actor = agent.actor().params();
  p.best_actor.biases[0].setConstant(0.125f);
  for (double r : {-3.0, -2.0, -1.0}) p.AddReturn(r, 2);
  p.wall_s = 42.5;
  ASSERT_TRUE(SaveRunState(path, PolicyOf(agent), agent, &replay, rng, p, "name: x\n").ok());

  // The state is also a policy, with the decision interval.
  EXPECT_EQ(nn::Policy::Load(path).value().decision_interval(), 5);

  ddpg::Agent agent2(SmallAgent(), 2);
  ddpg::ReplayBuffer replay2(10, 3, 3, 2);
  std::mt19937_64 rng2(1);
  RunProgress q;
  ASSERT_TRUE(LoadRunState(path, &agent2, &replay2, &rng2, &q).ok());
  EXPECT_EQ(q.completed, 12);
  EXPECT_EQ(q.next_index, 20);
  EXPECT_EQ(q.env_steps, 2400);
  EXPECT_EQ(q.updates_done, 2000);
  EXPECT_EQ(q.diverged, 2);
  EXPECT_EQ(q.abandoned, 1);
  EXPECT_EQ(q.best_return, -0.75);
  EXPECT_EQ(q.best_episode, 9);
  EXPECT_EQ(q.best_info["episode"], 9);
  EXPECT_EQ(q.best_actor.biases[0](0), 0.125f);
  EXPECT_EQ(std::vector<double>(q.window.begin(), q.window.end()), (std::vector<double>{-2.0, -1.0}));
  EXPECT_EQ(*q.average(), -1.5);
  EXPECT_EQ(q.wall_s, 42.5);
  EXPECT_EQ(replay2.size(), 4);
  EXPECT_EQ(rng2(), rng());
  EXPECT_TRUE(agent2.actor().params().weights[0].isApprox(agent.actor().params().weights[0], 0.0f));

  // Without the replay, and with other network sizes: the error names the tensor.
  ASSERT_TRUE(SaveRunState(path, PolicyOf(agent), agent, nullptr, rng, p, "").ok());
  ddpg::ReplayBuffer empty(10, 3, 3, 2);
  ASSERT_TRUE(LoadRunState(path, &agent2, &empty, &rng2, &q).ok());
  EXPECT_EQ(empty.size(), 0);
  ddpg::AgentOptions wider = SmallAgent();
  wider.actor_hidden = {16};
  ddpg::Agent other(wider, 1);
  const absl::Status s = LoadRunState(path, &other, &empty, &rng2, &q);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find(path + ": checkpoint: tensor 'actor/w0' has shape [8,3], expected [16,3]"),
            absl::string_view::npos)
      << s;
  // A policy file is not a state.
  ASSERT_TRUE(PolicyOf(agent).Save(path).ok());
  EXPECT_NE(LoadRunState(path, &agent2, &empty, &rng2, &q).message().find("not a trainer state"),
            absl::string_view::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace aeropilot::trainer
