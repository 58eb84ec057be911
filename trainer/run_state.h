// The resumable state of a run: its counters (RunProgress) plus the agent,
// the replay buffer and the replay sampler's generator, saved whole to
// DIR/state.apck (docs/checkpoint-format.md, "Trainer state") and read back
// by --resume. A state file is also a loadable policy (its policy part).
#pragma once

#include <cstdint>
#include <deque>
#include <limits>
#include <optional>
#include <random>
#include <string>

#include <absl/status/status.h>
#include <nlohmann/json.hpp>

#include "nn/mlp.h"
#include "nn/policy.h"
#include "trainer/ddpg/agent.h"
#include "trainer/ddpg/replay_buffer.h"

namespace aeropilot::trainer {

inline constexpr char kStateKind[] = "aeropilot.trainer_state";

struct RunProgress {
  int64_t completed = 0;    // finished episodes (rows of episodes.csv)
  int64_t next_index = 0;   // episodes started (their seeds are EpisodeSeed(seed, index))
  int64_t env_steps = 0, updates_done = 0, diverged = 0, abandoned = 0;
  double best_return = -std::numeric_limits<double>::infinity();
  int64_t best_episode = -1;      // -1: no finished episode yet
  nlohmann::json best_info;        // info of best_actor.apck
  nn::Parameters best_actor;       // its actor, so a resume can rewrite it
  std::deque<double> window;       // returns of the last average_window episodes
  double window_sum = 0.0;
  double wall_s = 0.0;

  // Adds a finished episode's return to the moving window of `size`.
  void AddReturn(double ret, int size);
  std::optional<double> average() const;
};

// Writes the state atomically. `policy` is the current actor as a policy
// (the state's policy part); `replay` may be null (checkpoint.save_replay false).
absl::Status SaveRunState(const std::string& path, const nn::Policy& policy, const ddpg::Agent& agent,
                          const ddpg::ReplayBuffer* replay, const std::mt19937_64& replay_rng,
                          const RunProgress& progress, const std::string& config_yaml);

// Reads a state written by SaveRunState into objects built with the same
// config. Fails naming the file and the tensor or field on a state that
// does not fit (another kind, other network sizes, a missing entry).
absl::Status LoadRunState(const std::string& path, ddpg::Agent* agent, ddpg::ReplayBuffer* replay,
                          std::mt19937_64* replay_rng, RunProgress* progress);

}  // namespace aeropilot::trainer
