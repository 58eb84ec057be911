// EpisodeOptions (aeropilot.v1) <-> sim::EpisodeRequest, and the options in
// effect of a resolved episode. Names, bounds and defaults are the sim's
// (sim::EpisodeOptionDefs, sim::ValidateEpisodeRequest): nothing here repeats
// them. Every option of the sim's table has its field, the divergence rule
// (alpha_limit_deg, reward_floor, diverged_step_reward) included.
#pragma once

#include "absl/status/statusor.h"
#include "aeropilot/v1/env.pb.h"
#include "server/sim/episode_config.h"
#include "server/sim/options.h"

namespace aeropilot::protocol {

// proto options -> a valid sim request (unset fields stay unset). Checks what
// the proto admits but the sim types cannot hold (unknown enum values,
// aero_scale of a length other than 0 or 9), then sim::ValidateEpisodeRequest.
// Errors: INVALID_ARGUMENT "<field>: <why>", e.g. "aero_scale: 5 factors
// given, expected 0 or 9 (a_a a_n b_n c_n d_n a_m b_m c_m d_m)"; callers add
// their path with PrefixField.
absl::StatusOr<sim::EpisodeRequest> ToEpisodeRequest(const v1::EpisodeOptions& options);

// sim request -> proto options: the set fields only (the inverse of
// ToEpisodeRequest for a valid request).
void FillEpisodeOptions(const sim::EpisodeRequest& request, v1::EpisodeOptions* out);

// The options in effect of an episode resolved to `config`, every default
// filled in (sim::ResolvedRequest): resubmitted, they give the same episode
// bit for bit. An unset alpha limit or reward floor ("none") stays unset.
void FillResolvedOptions(const sim::EpisodeConfig& config, v1::EpisodeOptions* out);

// The same for an episode resolved from `request`: fields the request set
// are echoed exactly as sent (alpha0_deg 5.3 stays 5.3, not the degrees
// recomputed from the radians).
void FillResolvedOptions(const sim::EpisodeRequest& request, const sim::EpisodeConfig& config,
                         v1::EpisodeOptions* out);

v1::RewardVariant ToProto(sim::RewardVariant reward);
v1::ActionMode ToProto(sim::ActionMode mode);

}  // namespace aeropilot::protocol
