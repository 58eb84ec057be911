// World settings (the settings of CreateWorld, ResetWorld and Reset) as
// aeropilot episode options. A setting is an episode option under its own
// name: the names, bounds and defaults are those of sim::EpisodeOptionDefs(),
// and the value goes to the aeropilot.v1.EpisodeOptions field of that name,
// so the episode is checked and resolved exactly as EnvService's Reset does.
//   - number fields (alpha0_deg, mach0, ...): a numeric scalar of any dtype;
//   - integer fields (seed, substeps, max_steps): an integer scalar;
//   - enum fields (reward, action_mode): the enum's number, or its value name
//     without the enum's prefix, in lower case ("shaped", "fin");
//   - aero_scale: a numeric tensor of its 9 factors.
// Every error is INVALID_ARGUMENT naming the setting ("settings.mach0: 5 is
// outside [2, 4]").
#pragma once

#include <string>

#include <absl/status/statusor.h>
#include <google/protobuf/map.h>

#include "aeropilot/v1/env.pb.h"
#include "dm_env_rpc/v1/dm_env_rpc.pb.h"
#include "server/sim/episode_config.h"

namespace aeropilot::dm_env_rpc {

namespace proto = ::dm_env_rpc::v1;  // the generated protocol

using Settings = google::protobuf::Map<std::string, proto::Tensor>;

// `base` with the options named in `settings` replaced, checked whole.
absl::StatusOr<v1::EpisodeOptions> MergeSettings(const v1::EpisodeOptions& base,
                                                 const Settings& settings);

// The action mode an episode with `options` (valid) flies in.
sim::ActionMode ActionModeOf(const v1::EpisodeOptions& options);

}  // namespace aeropilot::dm_env_rpc
