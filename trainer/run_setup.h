// What a run takes from the env server's contract, resolved once at connect:
// the observation and action spaces of the configured action mode (sizes,
// names, action bounds), the default episode length, and the episode
// options every reset sends (the config's env and divergence sections).
//
// The server owns the options' ranges: CheckEpisodeOptions has it check the
// run's options with one reset before training starts, so a config it would
// reject is refused in the server's own words, prefixed with the config
// field (e.g. "env.mach0: the env server refuses the run's episode options:
// episodes[0].options.mach0: 12 is outside [2, 4]").
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <absl/status/status.h>
#include <absl/status/statusor.h>

#include "aeropilot/v1/env.pb.h"
#include "nn/action_map.h"
#include "nn/observation_normaliser.h"
#include "trainer/ddpg/agent.h"
#include "trainer/ddpg/config.h"
#include "trainer/env_session.h"
#include "trainer/gain_table.h"

namespace aeropilot::trainer {

struct RunSetup {
  int observation_size = 0;
  int action_size = 0;
  int critic_observation_size = 0;
  int max_steps = 0;  // env.max_steps, or the server's episode length
  nn::ObservationNormaliser normaliser;
  nn::ActionMap action_map;
  ddpg::AgentOptions agent;               // sizes and the learning-rate schedule's horizon set
  v1::EpisodeOptions episode_options;     // every reset's options except the seed
  std::optional<GainTable> pretrain;      // network.pretrain_table, read and mapped
};

// Fails (InvalidArgument, naming the config field) where the config does
// not fit the server's spaces: sizes of observation.offset/scale,
// network.initial_gains, noise.sigma, a custom action_map (also its bounds
// against the server's action bounds), agent.action_repeat against the
// episode length, sign_aware in fin mode, network.pretrain_table (gain_table.h).
absl::StatusOr<RunSetup> ResolveRunSetup(const ddpg::TrainerConfig& config,
                                         const v1::GetSpecResponse& spec);

// The server's spec over an open session.
absl::StatusOr<v1::GetSpecResponse> FetchSpec(EnvSession& session);

// Starts one episode with `options` on the open `session` and closes it
// again. The server's rejection becomes InvalidArgument naming the config
// field, then the server's message. A broken stream is Unavailable.
absl::Status CheckEpisodeOptions(EnvSession& session, const v1::EpisodeOptions& options);

// The config field that sets EpisodeOptions field `option` ("" if none).
std::string ConfigFieldOfOption(const std::string& option);

}  // namespace aeropilot::trainer
