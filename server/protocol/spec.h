// The sim's part of GetSpec: observation and action spaces of both action
// modes, dt, the default episode length and every episode option with its
// unit, bounds and default (NaN: drawn or fresh; +-inf: none), all read from
// the sim's tables (sim/action_space.h, sim::EpisodeOptionDefs).
#pragma once

#include "aeropilot/v1/env.pb.h"

namespace aeropilot::protocol {

// Fills every field but limits and server_version (the server's own).
void FillSimSpec(v1::GetSpecResponse* out);

}  // namespace aeropilot::protocol
