// Config files parse, flags override them by YAML path, bad entries are named.
#include <filesystem>

#include <CLI/CLI.hpp>
#include <gtest/gtest.h>

#include "trainer/config_flags.h"
#include "trainer/ddpg/config.h"

namespace aeropilot::ddpg {
namespace {

std::string ConfigDir() { return std::string(AEROPILOT_SOURCE_DIR) + "/trainer/configs"; }

TEST(Config, PaperFileHoldsTheTables) {
  const TrainerConfig c = ParseConfig(LoadConfigFile(ConfigDir() + "/paper.yaml"));
  EXPECT_EQ(c.episodes, 1000);
  EXPECT_EQ(c.env.max_steps, 200);
  EXPECT_EQ(c.batch_size, 64);
  EXPECT_EQ(c.replay_capacity, 500000);
  EXPECT_DOUBLE_EQ(c.agent.actor_adam.learning_rate, 1e-3);
  EXPECT_DOUBLE_EQ(c.agent.critic_adam.learning_rate, 1e-3);
  EXPECT_DOUBLE_EQ(c.agent.critic_adam.l2, 6e-3);
  EXPECT_DOUBLE_EQ(c.agent.actor_adam.grad_clip_norm, 1.0);
  EXPECT_DOUBLE_EQ(c.agent.gamma, 0.99);
  EXPECT_DOUBLE_EQ(c.agent.tau, 1e-3);
  EXPECT_DOUBLE_EQ(c.noise.theta, 0.15);
  EXPECT_EQ(c.noise.sigma, std::vector<double>{0.1});
  EXPECT_DOUBLE_EQ(c.noise.sigma_decay, 1e-6);
  EXPECT_DOUBLE_EQ(c.noise.dt, 0.01);
  EXPECT_EQ(c.agent.actor_hidden, (std::vector<int>{64, 64}));
  EXPECT_FALSE(c.agent.twin_critics);
  EXPECT_EQ(c.ActionMap().dims()[2].high, 100.0);
  EXPECT_NEAR(c.Normaliser().scale()[0], 20 * 3.14159265358979 / 180, 1e-12);
  EXPECT_EQ(c.Normaliser().scale()[2], 14000.0);
}

TEST(Config, EveryShippedFileParsesAndRoundTrips) {
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(ConfigDir())) {
    if (entry.path().extension() != ".yaml") continue;
    ++n;
    SCOPED_TRACE(entry.path().string());
    const TrainerConfig c = ParseConfig(LoadConfigFile(entry.path().string()));
    // The saved effective config parses back to the same config.
    const TrainerConfig again = ParseConfig(YAML::Load(ConfigToYaml(c)));
    EXPECT_EQ(ConfigToYaml(again), ConfigToYaml(c));
  }
  EXPECT_GE(n, 6);
}

TEST(Config, VariantsDifferWhereTheyShould) {
  auto load = [](const char* f) { return ParseConfig(LoadConfigFile(ConfigDir() + "/" + f)); };
  EXPECT_EQ(load("paper_unshaped.yaml").env.reward, "unshaped");
  EXPECT_FALSE(load("paper_no_normalisation.yaml").normalise);
  EXPECT_EQ(load("paper_no_normalisation.yaml").Normaliser().scale()[2], 1.0);
  const TrainerConfig fin = load("paper_fin_scratch.yaml");
  EXPECT_EQ(fin.env.action_mode, "fin");
  EXPECT_EQ(fin.ObservationSize(), 6);
  EXPECT_EQ(fin.ActionSize(), 1);
  EXPECT_EQ(fin.env.initial, "fixed");
  EXPECT_EQ(load("paper_fixed_setpoint.yaml").env.mach0, 3.0);
  const TrainerConfig def = load("aeropilot.yaml");
  EXPECT_FALSE(def.agent.twin_critics);  // measured: the TD3 options did not help
  EXPECT_EQ(def.action_repeat, 10);
  EXPECT_EQ(def.critic_observation, "full_state");
  EXPECT_EQ(def.CriticObservationSize(), 11);
  EXPECT_GT(def.ActionMap().dims()[0].low, 0.0);
  EXPECT_LT(def.ActionMap().dims()[3].high, 0.0);
}

TEST(Config, FlagsOverrideTheFileByPath) {
  CLI::App app;
  trainer::ConfigOverrides overrides;
  trainer::AddConfigFlags(app, &overrides);
  const char* argv[] = {"x", "--episodes", "7", "--seed", "99", "--gamma", "0.9", "--sigma", "[0.01, 0.02, 0.03, 0.04]",
                        "--reward", "unshaped", "--set", "agent.tau=0.02", "--set", "run.max_wall_s=5"};
  app.parse(static_cast<int>(std::size(argv)), const_cast<char**>(argv));
  YAML::Node root = LoadConfigFile(ConfigDir() + "/paper.yaml");
  for (const auto& [path, value] : overrides) SetConfigValue(root, path, value);
  const TrainerConfig c = ParseConfig(root);
  EXPECT_EQ(c.episodes, 7);
  EXPECT_EQ(c.seed, 99u);
  EXPECT_DOUBLE_EQ(c.agent.gamma, 0.9);
  EXPECT_EQ(c.noise.sigma, (std::vector<double>{0.01, 0.02, 0.03, 0.04}));
  EXPECT_EQ(c.env.reward, "unshaped");
  EXPECT_DOUBLE_EQ(c.agent.tau, 0.02);
  EXPECT_DOUBLE_EQ(c.max_wall_s, 5.0);
  // Untouched entries keep the file's values.
  EXPECT_EQ(c.batch_size, 64);
}

std::string ErrorOf(const std::string& path, const std::string& value) {
  YAML::Node root = LoadConfigFile(ConfigDir() + "/paper.yaml");
  try {
    SetConfigValue(root, path, value);
    ParseConfig(root);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Config, BadEntriesNameTheirField) {
  EXPECT_EQ(ErrorOf("agent.gamma", "1.5").rfind("agent.gamma: 1.5 is outside", 0), 0u);
  EXPECT_EQ(ErrorOf("agent.batch_size", "many").rfind("agent.batch_size: cannot read", 0), 0u);
  EXPECT_EQ(ErrorOf("env.reward", "sparse").rfind("env.reward: 'sparse' is not one of", 0), 0u);
  EXPECT_EQ(ErrorOf("agent.gama", "0.9"), "agent.gama: unknown entry");
  EXPECT_EQ(ErrorOf("noise.sigma", "[0.1, 0.2]").rfind("noise.sigma: need 1 or 4", 0), 0u);
  EXPECT_EQ(ErrorOf("agent.action_repeat", "7").rfind("agent.action_repeat: 7 does not divide", 0), 0u);
  EXPECT_NE(ErrorOf("action_map", "wobbly").find("action_map"), std::string::npos);
  EXPECT_EQ(ErrorOf("network.initial_gains", "[1, 2]").rfind("network.initial_gains", 0), 0u);
  EXPECT_THROW(LoadConfigFile("/nonexistent.yaml"), ConfigError);
}

}  // namespace
}  // namespace aeropilot::ddpg
