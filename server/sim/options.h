// The one definition of every episode option (name, unit, default, bounds),
// shared by request validation, GetSpec and the docs; and the resolution of a
// partial request into an EpisodeConfig (unset initial conditions drawn from
// the envelope with the episode's seed).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "absl/status/status.h"
#include "server/sim/episode_config.h"

namespace aeropilot::sim {

struct OptionDef {
  const char* name;         // field name in EpisodeOptions
  const char* unit;
  const char* description;
  double default_value;     // NaN: drawn from the envelope / fresh
  double min;               // inclusive bounds
  double max;
};

// Every option, in EpisodeOptions field order.
std::span<const OptionDef> EpisodeOptionDefs();
// The definition named `name`; nullptr if none.
const OptionDef* FindOptionDef(const std::string& name);

// A request for an episode: unset fields take defaults (or are drawn).
struct EpisodeRequest {
  std::optional<uint64_t> seed;
  std::optional<double> alpha0_deg, mach0, h0_m, command_mps2;
  std::optional<RewardVariant> reward;
  std::optional<ActionMode> action_mode;
  std::optional<int64_t> substeps;
  std::optional<AeroScale> aero_scale;
  std::optional<int64_t> max_steps;
  std::optional<double> alpha_limit_deg, reward_floor, diverged_step_reward;
};

// Checks every set field against its definition. OK if valid, else
// INVALID_ARGUMENT with the message "<field>: <why>" for the first bad field
// (non-finite values and values outside [min, max] are bad), e.g.
// "aero_scale[4] (d_n): must be finite, got nan".
absl::Status ValidateEpisodeRequest(const EpisodeRequest& request);

// Fills the unset fields: seed from `fresh_seed` when unset; alpha0, Mach0
// and h0 drawn uniformly from the envelope with a generator seeded by the
// seed (so the same seed gives the same start). `request` must be valid.
EpisodeConfig ResolveEpisodeConfig(const EpisodeRequest& request, uint64_t fresh_seed);

// The inverse of ResolveEpisodeConfig: a request with every option set that
// resolves to exactly `config` (bit for bit, whatever the fresh seed). The
// angles are given in degrees that convert back to the config's radians
// exactly; an infinite alpha limit or reward floor ("none") stays unset.
// `config` must come from ResolveEpisodeConfig (possibly with aero_scale
// replaced by valid factors).
EpisodeRequest ResolvedRequest(const EpisodeConfig& config);

}  // namespace aeropilot::sim
