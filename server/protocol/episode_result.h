// sim state and step outcomes -> State and EpisodeResult (aeropilot.v1).
#pragma once

#include <cstdint>

#include "aeropilot/v1/env.pb.h"
#include "server/sim/episode.h"

namespace aeropilot::protocol {

void FillState(const sim::EpisodeSnapshot& snapshot, v1::State* out);

// episode_id, observation (sim::Episode::Observe) and state of `episode`,
// and the reward, terminated and truncated of `outcome` as the sim decided
// them (a reset is the outcome {}).
void FillResult(uint64_t episode_id, const sim::Episode& episode, const sim::StepOutcome& outcome,
                v1::EpisodeResult* out);

}  // namespace aeropilot::protocol
