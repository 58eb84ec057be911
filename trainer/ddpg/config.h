// The trainer's configuration: every entry of the paper's tables plus the
// options of the default recipe, read from YAML (trainer/configs/*.yaml).
// Flags override file entries by YAML path before parsing, so a flag and a
// file entry can never disagree about a name, default or bound.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "trainer/ddpg/agent.h"
#include "trainer/ddpg/ou_noise.h"
#include "nn/action_map.h"
#include "nn/observation_normaliser.h"

namespace aeropilot::ddpg {

// Thrown for a bad entry; the message starts with the YAML path of the field.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct EnvConfig {
  std::string reward = "shaped";      // shaped | unshaped
  std::string action_mode = "gains";  // gains | fin
  std::string initial = "random";     // random (over the envelope) | fixed
  double alpha0_deg = 0.0, mach0 = 3.0, h0_m = 10000.0;  // used when initial = fixed
  double command_mps2 = 100.0;
  int substeps = 5;
  int max_steps = 200;  // the paper's maximum permissible steps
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
  std::vector<double> obs_offset;  // empty: the paper's (0, 0, 0)
  std::vector<double> obs_scale;   // empty: the paper's (20 deg, 4, 14000 m) (fin mode: see .cc)
  std::string critic_observation = "policy";  // policy | full_state
  std::string action_map_name = "paper";     // paper | sign_aware | custom
  std::vector<nn::ActionDimension> action_map_custom;
  std::vector<double> initial_gains;  // optional warm start (physical action)

  AgentOptions agent;
  int batch_size = 64;
  int64_t replay_capacity = 500000;
  double updates_per_step = 1.0;     // per control step
  int action_repeat = 1;             // control steps a decision is held (1: the paper)
  int64_t warmup_steps = 0;          // env steps collected before the first update
  int64_t critic_warmup_updates = 0; // updates that train the critics only

  OuOptions noise;
  std::string noise_type = "ou";  // ou | gaussian (i.i.d., sigma per step, same decay)

  double divergence_alpha_deg = 60.0;  // |alpha| beyond this ends the episode as diverged
  double divergence_penalty_per_step = 10.0;
  bool bootstrap_on_truncation = true;

  int checkpoint_every = 100;  // episodes between whole-state saves (state.apck)
  int snapshot_every = 50;     // episodes between actor snapshots (actors/actor_<n>.apck)
  bool save_replay = true;
  int average_window = 30;
  double max_wall_s = 0.0;        // wall seconds of this invocation (0: no limit)
  double server_loss_timeout_s = 60.0;  // stop if no server answers for this long

  // Derived helpers.
  nn::ActionMap ActionMap() const;
  nn::ObservationNormaliser Normaliser() const;
  int ObservationSize() const { return env.action_mode == "fin" ? 6 : 3; }
  int ActionSize() const { return env.action_mode == "fin" ? 1 : 4; }
  int CriticObservationSize() const;
};

// Parses a YAML tree (unknown keys are errors: a typo must not pass silently).
TrainerConfig ParseConfig(const YAML::Node& root);
YAML::Node LoadConfigFile(const std::string& path);
// Sets `path` (dotted, e.g. "agent.tau") to `value` (YAML scalar or flow
// sequence text like "[0.1, 0.2]") in `root`.
void SetConfigValue(YAML::Node& root, const std::string& path, const std::string& value);
// The effective configuration as YAML (saved beside the outputs).
std::string ConfigToYaml(const TrainerConfig& config);

}  // namespace aeropilot::ddpg
