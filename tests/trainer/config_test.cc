// Config files parse, flags override them by YAML path, bad entries are named.
#include <filesystem>

#include <CLI/CLI.hpp>
#include <gtest/gtest.h>

#include "trainer/config_flags.h"
#include "trainer/ddpg/config.h"

namespace aeropilot::ddpg {
namespace {

std::string ConfigDir() { return std::string(AEROPILOT_SOURCE_DIR) + "/trainer/configs"; }

TrainerConfig Load(const std::string& file) {
  absl::StatusOr<YAML::Node> root = LoadConfigFile(ConfigDir() + "/" + file);
  EXPECT_TRUE(root.ok()) << root.status();
  absl::StatusOr<TrainerConfig> c = ParseConfig(*root);
  EXPECT_TRUE(c.ok()) << c.status();
  return c.value_or(TrainerConfig{});
}

TEST(Config, PaperFileHoldsTheTables) {
  const TrainerConfig c = Load("paper.yaml");
  EXPECT_EQ(c.episodes, 1000);
  EXPECT_EQ(c.env.max_steps, 200);
  EXPECT_EQ(c.batch_size, 64);
  EXPECT_EQ(c.replay_capacity, 500000);
  EXPECT_DOUBLE_EQ(c.agent.actor_adam.learning_rate, 1e-3);
  EXPECT_DOUBLE_EQ(c.agent.critic_adam.learning_rate, 1e-3);
  EXPECT_DOUBLE_EQ(c.agent.critic_adam.l2, 6e-3);
  EXPECT_DOUBLE_EQ(c.agent.actor_adam.grad_clip_norm, 1.0);
  EXPECT_DOUBLE_EQ(c.gamma, 0.99);
  EXPECT_DOUBLE_EQ(c.agent.tau, 1e-3);
  EXPECT_DOUBLE_EQ(c.noise.theta, 0.15);
  EXPECT_EQ(c.noise.sigma, std::vector<double>{0.1});
  EXPECT_DOUBLE_EQ(c.noise.sigma_decay, 1e-6);
  EXPECT_DOUBLE_EQ(c.noise.dt, 0.01);
  EXPECT_EQ(c.noise_type, NoiseType::kOu);
  EXPECT_EQ(c.agent.actor_hidden, (std::vector<int>{64, 64}));
  EXPECT_FALSE(c.agent.twin_critics);
  EXPECT_EQ(c.action_map, ActionMapKind::kPaper);
  EXPECT_DOUBLE_EQ(c.divergence_alpha_deg, 60.0);
  EXPECT_DOUBLE_EQ(c.divergence_penalty_per_step, 10.0);
}

TEST(Config, EveryShippedFileParsesAndRoundTrips) {
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(ConfigDir())) {
    if (entry.path().extension() != ".yaml") continue;
    ++n;
    SCOPED_TRACE(entry.path().string());
    const TrainerConfig c = Load(entry.path().filename().string());
    // The saved config parses back to the same config.
    const absl::StatusOr<TrainerConfig> again = ParseConfig(YAML::Load(ConfigToYaml(c)));
    ASSERT_TRUE(again.ok()) << again.status();
    EXPECT_EQ(ConfigToYaml(*again), ConfigToYaml(c));
  }
  EXPECT_GE(n, 6);
}

TEST(Config, VariantsDifferWhereTheyShould) {
  EXPECT_EQ(Load("paper_unshaped.yaml").env.reward, RewardVariant::kUnshaped);
  EXPECT_FALSE(Load("paper_no_normalisation.yaml").normalise);
  const TrainerConfig fin = Load("paper_fin_scratch.yaml");
  EXPECT_EQ(fin.env.action_mode, nn::ActionMode::kFin);
  EXPECT_EQ(fin.env.initial, InitialState::kFixed);
  EXPECT_EQ(Load("paper_fixed_setpoint.yaml").env.mach0, 3.0);
  const TrainerConfig def = Load("aeropilot.yaml");
  EXPECT_FALSE(def.agent.twin_critics);  // measured: the TD3 options did not help
  EXPECT_EQ(def.action_repeat, 10);
  EXPECT_EQ(def.critic_observation, CriticObservation::kFullState);
  ASSERT_EQ(def.action_map, ActionMapKind::kCustom);
  EXPECT_GT(def.action_map_custom[0].low, 0.0);
  EXPECT_LT(def.action_map_custom[3].high, 0.0);
}

// The schedule and n-step options: off by default (the shipped recipes'
// numbers do not move), set by --set, and kept in the saved config.
TEST(Config, LearningRateScheduleAndNStepAreAgentOptions) {
  const TrainerConfig def = Load("aeropilot.yaml");
  EXPECT_EQ(def.agent.learning_rate_schedule.kind, LearningRateScheduleKind::kConstant);
  EXPECT_EQ(def.n_step, 1);
  YAML::Node root = LoadConfigFile(ConfigDir() + "/aeropilot.yaml").value();
  ASSERT_TRUE(SetConfigValue(root, "agent.learning_rate_schedule", "cosine").ok());
  ASSERT_TRUE(SetConfigValue(root, "agent.learning_rate_final_fraction", "0.25").ok());
  ASSERT_TRUE(SetConfigValue(root, "agent.n_step", "3").ok());
  const TrainerConfig c = ParseConfig(root).value();
  EXPECT_EQ(c.agent.learning_rate_schedule.kind, LearningRateScheduleKind::kCosine);
  EXPECT_DOUBLE_EQ(c.agent.learning_rate_schedule.final_fraction, 0.25);
  EXPECT_EQ(c.n_step, 3);
  const TrainerConfig again = ParseConfig(YAML::Load(ConfigToYaml(c))).value();
  EXPECT_EQ(again.agent.learning_rate_schedule.kind, LearningRateScheduleKind::kCosine);
  EXPECT_DOUBLE_EQ(again.agent.learning_rate_schedule.final_fraction, 0.25);
  EXPECT_EQ(again.n_step, 3);
  ASSERT_TRUE(SetConfigValue(root, "agent.learning_rate_schedule", "linear").ok());
  EXPECT_EQ(ParseConfig(root)->agent.learning_rate_schedule.kind, LearningRateScheduleKind::kLinear);
}

TEST(Config, FlagsOverrideTheFileByPath) {
  CLI::App app;
  trainer::ConfigOverrides overrides;
  trainer::AddConfigFlags(app, &overrides);
  const char* argv[] = {"x", "--episodes", "7", "--seed", "99", "--gamma", "0.9", "--sigma", "[0.01, 0.02, 0.03, 0.04]",
                        "--reward", "unshaped", "--set", "agent.tau=0.02", "--set", "run.max_wall_s=5",
                        "--set", "noise.type=gaussian"};
  app.parse(static_cast<int>(std::size(argv)), const_cast<char**>(argv));
  YAML::Node root = LoadConfigFile(ConfigDir() + "/paper.yaml").value();
  for (const auto& [path, value] : overrides) ASSERT_TRUE(SetConfigValue(root, path, value).ok());
  const TrainerConfig c = ParseConfig(root).value();
  EXPECT_EQ(c.episodes, 7);
  EXPECT_EQ(c.seed, 99u);
  EXPECT_DOUBLE_EQ(c.gamma, 0.9);
  EXPECT_EQ(c.noise.sigma, (std::vector<double>{0.01, 0.02, 0.03, 0.04}));
  EXPECT_EQ(c.env.reward, RewardVariant::kUnshaped);
  EXPECT_DOUBLE_EQ(c.agent.tau, 0.02);
  EXPECT_DOUBLE_EQ(c.max_wall_s, 5.0);
  EXPECT_EQ(c.noise_type, NoiseType::kGaussian);
  // Untouched entries keep the file's values.
  EXPECT_EQ(c.batch_size, 64);
}

std::string ErrorOf(const std::string& path, const std::string& value) {
  YAML::Node root = LoadConfigFile(ConfigDir() + "/paper.yaml").value();
  if (absl::Status s = SetConfigValue(root, path, value); !s.ok()) return std::string(s.message());
  const absl::StatusOr<TrainerConfig> c = ParseConfig(root);
  if (c.ok()) return "no error";
  EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
  return std::string(c.status().message());
}

TEST(Config, BadEntriesNameTheirField) {
  EXPECT_EQ(ErrorOf("agent.gamma", "1.5").rfind("agent.gamma: 1.5 is outside", 0), 0u);
  EXPECT_EQ(ErrorOf("agent.batch_size", "many").rfind("agent.batch_size: cannot read", 0), 0u);
  EXPECT_EQ(ErrorOf("env.reward", "sparse").rfind("env.reward: 'sparse' is not one of shaped|unshaped", 0), 0u);
  EXPECT_EQ(ErrorOf("noise.type", "pink").rfind("noise.type: 'pink' is not one of ou|gaussian", 0), 0u);
  EXPECT_EQ(ErrorOf("agent.gama", "0.9"), "agent.gama: unknown entry");
  EXPECT_EQ(ErrorOf("env.mach0", "fast").rfind("env.mach0: cannot read", 0), 0u);
  EXPECT_NE(ErrorOf("action_map", "wobbly").find("action_map"), std::string::npos);
  EXPECT_EQ(ErrorOf("action_map", "[{name: K, low: 1, high: 0}]").rfind("action_map[0] (K): need finite low < high", 0), 0u);
  EXPECT_EQ(ErrorOf(".agent", "1"), "override '.agent': empty key");
  // Option values are the server's to judge: the parser takes them as they are.
  EXPECT_EQ(ErrorOf("env.mach0", "12"), "no error");
  EXPECT_EQ(ErrorOf("divergence.alpha_max_deg", "500"), "no error");
  EXPECT_EQ(ErrorOf("agent.learning_rate_schedule", "step"),
            "agent.learning_rate_schedule: 'step' is not one of constant|linear|cosine");
  EXPECT_EQ(ErrorOf("agent.learning_rate_final_fraction", "1.5"),
            "agent.learning_rate_final_fraction: 1.5 is outside [0, 1]");
  EXPECT_EQ(ErrorOf("agent.learning_rate_final_fraction", "-0.1"),
            "agent.learning_rate_final_fraction: -0.1 is outside [0, 1]");
  EXPECT_EQ(ErrorOf("agent.n_step", "0"), "agent.n_step: 0 is outside [1, 1000]");
  EXPECT_EQ(ErrorOf("agent.n_step", "2.5").rfind("agent.n_step: cannot read", 0), 0u);
  const absl::StatusOr<YAML::Node> missing = LoadConfigFile("/nonexistent.yaml");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("/nonexistent.yaml"), absl::string_view::npos);
}

TEST(Config, PrioritisedReplayIsOffByDefaultAndBounded) {
  EXPECT_FALSE(Load("aeropilot.yaml").prioritised_replay.enabled);
  EXPECT_FALSE(Load("paper.yaml").prioritised_replay.enabled);
  EXPECT_EQ(ErrorOf("agent.priority_alpha", "-1").rfind("agent.priority_alpha: -1 is outside", 0), 0u);
  EXPECT_EQ(ErrorOf("agent.priority_beta0", "1.5").rfind("agent.priority_beta0: 1.5 is outside", 0), 0u);
  EXPECT_EQ(ErrorOf("agent.priority_epsilon", "0").rfind("agent.priority_epsilon: 0 is outside", 0), 0u);
  TrainerConfig c = Load("aeropilot.yaml");
  c.prioritised_replay = {true, 0.7, 0.5, 1e-4};
  const TrainerConfig back = ParseConfig(YAML::Load(ConfigToYaml(c))).value();
  EXPECT_TRUE(back.prioritised_replay.enabled);
  EXPECT_EQ(back.prioritised_replay.alpha, 0.7);
  EXPECT_EQ(back.prioritised_replay.beta0, 0.5);
  EXPECT_EQ(back.prioritised_replay.epsilon, 1e-4);
}

}  // namespace
}  // namespace aeropilot::ddpg
