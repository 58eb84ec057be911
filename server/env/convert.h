// Conversions between the protocol (aeropilot.v1) and the simulation core.
// Option names, bounds and defaults come from sim::EpisodeOptionDefs() and
// the spaces from sim/action_space.h: nothing here repeats them.
#pragma once

#include <string>

#include "aeropilot/v1/env.pb.h"
#include "server/env/config.h"
#include "server/sim/episode.h"
#include "server/sim/options.h"

namespace aeropilot::env {

// proto options -> sim request. Checks what the proto admits but the sim
// types cannot hold (unknown enum values, aero_scale of a length other than
// 0 or 9). Returns "" or "<field>: <why>" with `prefix` before the field,
// e.g. "episodes[2].options.aero_scale: 5 factors given, expected 0 or 9".
// The value ranges are left to sim::ValidateEpisodeRequest.
std::string ToEpisodeRequest(const v1::EpisodeOptions& options, const std::string& prefix,
                             sim::EpisodeRequest* out);

// The options in effect with every default filled in. Fields the request set
// are echoed exactly (so resubmitting them reproduces the episode bit for
// bit); drawn initial conditions are converted from the resolved config.
void FillResolvedOptions(const sim::EpisodeRequest& request, const sim::EpisodeConfig& config,
                         v1::EpisodeOptions* out);

void FillState(const sim::EpisodeSnapshot& snapshot, v1::State* out);

// episode_id, observation and state of `episode`, plus the step outcome.
void FillResult(uint64_t episode_id, const sim::Episode& episode, const sim::StepOutcome& outcome,
                v1::EpisodeResult* out);

// Everything but the limits and the version is fixed by the sim core.
v1::GetSpecResponse BuildSpec(const EnvLimits& limits);

}  // namespace aeropilot::env
