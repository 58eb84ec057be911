// A fully resolved episode configuration: every option has a value.
#pragma once

#include <cstdint>

#include "server/sim/aero.h"
#include "server/sim/constants.h"

namespace aeropilot::sim {

enum class RewardVariant { kShaped, kUnshaped };
enum class ActionMode { kGains, kFin };

struct EpisodeConfig {
  uint64_t seed = 0;
  double alpha0_rad = 0.0;
  double mach0 = 3.0;
  double h0_m = 10000.0;
  double command_mps2 = kDefaultCommand;
  RewardVariant reward = RewardVariant::kShaped;
  ActionMode action_mode = ActionMode::kGains;
  int substeps = kDefaultSubsteps;
  AeroScale aero_scale = kUnitAeroScale;
  int max_steps = kEpisodeSteps;
  // How an episode ends early (Episode::Step): |alpha| beyond the limit
  // (+inf: no limit) or a non-finite state terminates it, every reward is at
  // least `reward_floor` (-inf: no floor), and a terminated episode is
  // charged `diverged_step_reward` for every remaining step.
  double alpha_limit_rad = kInfinity;
  double reward_floor = -kInfinity;
  double diverged_step_reward = kDefaultDivergedStepReward;
};

}  // namespace aeropilot::sim
