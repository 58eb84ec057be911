// The trainer's configuration: every entry of the paper's tables plus the
// options of the default recipe, read from YAML (trainer/configs/*.yaml).
// Flags override file entries by YAML path before parsing, so a flag and a
// file entry can never disagree about a name, default or bound.
//
// What the env server owns (the ranges of the episode options, the
// observation and action spaces, the default episode length) is not checked
// here: trainer/run_setup.h reads it from the server's GetSpec and has the
// server check the run's episode options before training starts. Errors are
// absl::InvalidArgumentError whose message starts with the YAML path.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <absl/status/status.h>
#include <absl/status/statusor.h>
#include <yaml-cpp/yaml.h>

#include "nn/action_map.h"
#include "nn/policy.h"
#include "trainer/ddpg/agent.h"
#include "trainer/ddpg/exploration_noise.h"
#include "trainer/ddpg/ou_noise.h"

namespace aeropilot::ddpg {

enum class RewardVariant { kShaped, kUnshaped };
enum class InitialState { kRandom, kFixed };            // random: drawn by the server
enum class CriticObservation { kPolicy, kFullState };   // what the critic sees besides u
enum class ActionMapKind { kPaper, kSignAware, kCustom };

struct EnvConfig {
  RewardVariant reward = RewardVariant::kShaped;
  nn::ActionMode action_mode = nn::ActionMode::kGains;
  InitialState initial = InitialState::kRandom;
  double alpha0_deg = 0.0, mach0 = 3.0, h0_m = 10000.0;  // used when initial = fixed
  double command_mps2 = 100.0;
  int substeps = 5;
  std::optional<int> max_steps;  // unset: the server's episode length (GetSpec)
};

struct TrainerConfig {
  std::string name = "paper";
  uint64_t seed = 1;
  int episodes = 1000;
  EnvConfig env;

  // Parallelism: episodes stepped together per Session message, streams per --target.
  int episodes_per_worker = 8;
  int workers_per_target = 1;

  bool normalise = true;
  std::vector<double> obs_offset;  // empty: 0
  std::vector<double> obs_scale;   // empty: the paper's constants per observation (run_setup.cc)
  CriticObservation critic_observation = CriticObservation::kPolicy;
  ActionMapKind action_map = ActionMapKind::kPaper;
  std::vector<nn::ActionDimension> action_map_custom;  // kCustom
  std::vector<double> initial_gains;  // optional warm start (physical action)
  // Optional supervised pre-training of the actor before any RL update
  // (trainer/gain_table.h): a CSV of starts and their gains, fitted for
  // pretrain_steps full-batch Adam steps at pretrain_learning_rate.
  std::string pretrain_table;  // empty: none
  int pretrain_steps = 2000;
  double pretrain_learning_rate = 1e-3;

  AgentOptions agent;  // sizes and the schedule's horizon are filled in by run_setup
  double gamma = 0.99;               // discount per control step
  int n_step = 1;                    // decisions a transition's return spans before it bootstraps
  int batch_size = 64;
  int64_t replay_capacity = 500000;
  PriorityOptions prioritised_replay;  // agent.prioritised_replay, priority_*: off by default
  double updates_per_step = 1.0;     // per control step
  int action_repeat = 1;             // control steps a decision is held (1: the paper)
  int64_t warmup_steps = 0;          // env steps collected before the first update
  int64_t critic_warmup_updates = 0; // updates that train the critics only

  NoiseType noise_type = NoiseType::kOu;
  OuOptions noise;  // sigma, decay and sigma_min serve both types; mean, theta, dt OU only

  // The divergence rule, sent as episode options: |alpha| beyond
  // alpha_max_deg ends the episode (alpha_limit_deg); no step's reward is
  // below -penalty_per_step (reward_floor) and a diverged episode is charged
  // -penalty_per_step per remaining step (diverged_step_reward).
  double divergence_alpha_deg = 60.0;
  double divergence_penalty_per_step = 10.0;
  bool bootstrap_on_truncation = true;

  int checkpoint_every = 100;  // episodes between whole-state saves (state.apck)
  int snapshot_every = 50;     // episodes between actor snapshots (actors/actor_<n>.apck)
  bool save_replay = true;
  int average_window = 30;
  double max_wall_s = 0.0;        // wall seconds of this invocation (0: no limit)
  double server_loss_timeout_s = 60.0;  // stop if no server answers for this long
};

// Names as in the YAML files.
std::string_view RewardVariantName(RewardVariant v);
std::string_view CriticObservationName(CriticObservation v);
std::string_view NoiseTypeName(NoiseType v);
std::string_view LearningRateScheduleName(LearningRateScheduleKind v);

// Parses a YAML tree (unknown keys are errors: a typo must not pass silently).
absl::StatusOr<TrainerConfig> ParseConfig(const YAML::Node& root);
absl::StatusOr<YAML::Node> LoadConfigFile(const std::string& path);
// Sets `path` (dotted, e.g. "agent.tau") to `value` (YAML scalar or flow
// sequence text like "[0.1, 0.2]") in `root`.
absl::Status SetConfigValue(YAML::Node& root, const std::string& path, const std::string& value);
// The configuration as YAML (saved beside the outputs; ParseConfig reads it
// back to the same config).
std::string ConfigToYaml(const TrainerConfig& config);

}  // namespace aeropilot::ddpg
