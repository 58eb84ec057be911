#include "server/protocol/episode_options.h"

#include <string>

#include "server/sim/aero.h"

namespace aeropilot::protocol {
namespace {

absl::Status UnknownEnum(const char* field, int value, const char* type, const char* known) {
  return absl::InvalidArgumentError(std::string(field) + ": " + std::to_string(value) +
                                    " is not a" + type + " (" + known + ")");
}

}  // namespace

v1::RewardVariant ToProto(sim::RewardVariant reward) {
  return reward == sim::RewardVariant::kShaped ? v1::REWARD_VARIANT_SHAPED
                                               : v1::REWARD_VARIANT_UNSHAPED;
}

v1::ActionMode ToProto(sim::ActionMode mode) {
  return mode == sim::ActionMode::kGains ? v1::ACTION_MODE_GAINS : v1::ACTION_MODE_FIN;
}

absl::StatusOr<sim::EpisodeRequest> ToEpisodeRequest(const v1::EpisodeOptions& o) {
  sim::EpisodeRequest r;
  if (o.has_seed()) r.seed = o.seed();
  if (o.has_alpha0_deg()) r.alpha0_deg = o.alpha0_deg();
  if (o.has_mach0()) r.mach0 = o.mach0();
  if (o.has_h0_m()) r.h0_m = o.h0_m();
  if (o.has_command_mps2()) r.command_mps2 = o.command_mps2();
  switch (o.reward()) {
    case v1::REWARD_VARIANT_UNSPECIFIED: break;
    case v1::REWARD_VARIANT_SHAPED: r.reward = sim::RewardVariant::kShaped; break;
    case v1::REWARD_VARIANT_UNSHAPED: r.reward = sim::RewardVariant::kUnshaped; break;
    default:
      return UnknownEnum("reward", o.reward(), " RewardVariant",
                         "0 unspecified, 1 shaped, 2 unshaped");
  }
  switch (o.action_mode()) {
    case v1::ACTION_MODE_UNSPECIFIED: break;
    case v1::ACTION_MODE_GAINS: r.action_mode = sim::ActionMode::kGains; break;
    case v1::ACTION_MODE_FIN: r.action_mode = sim::ActionMode::kFin; break;
    default:
      return UnknownEnum("action_mode", o.action_mode(), "n ActionMode",
                         "0 unspecified, 1 gains, 2 fin");
  }
  if (o.has_substeps()) r.substeps = o.substeps();
  if (o.aero_scale_size() != 0) {
    if (o.aero_scale_size() != sim::kAeroCoefficientCount) {
      return absl::InvalidArgumentError(
          "aero_scale: " + std::to_string(o.aero_scale_size()) + " factors given, expected 0 or " +
          std::to_string(sim::kAeroCoefficientCount) + " (a_a a_n b_n c_n d_n a_m b_m c_m d_m)");
    }
    sim::AeroScale scale;
    for (int i = 0; i < sim::kAeroCoefficientCount; ++i) scale[i] = o.aero_scale(i);
    r.aero_scale = scale;
  }
  if (o.has_max_steps()) r.max_steps = o.max_steps();
  if (o.has_alpha_limit_deg()) r.alpha_limit_deg = o.alpha_limit_deg();
  if (o.has_reward_floor()) r.reward_floor = o.reward_floor();
  if (o.has_diverged_step_reward()) r.diverged_step_reward = o.diverged_step_reward();
  if (absl::Status valid = sim::ValidateEpisodeRequest(r); !valid.ok()) return valid;
  return r;
}

void FillEpisodeOptions(const sim::EpisodeRequest& r, v1::EpisodeOptions* out) {
  out->Clear();
  if (r.seed) out->set_seed(*r.seed);
  if (r.alpha0_deg) out->set_alpha0_deg(*r.alpha0_deg);
  if (r.mach0) out->set_mach0(*r.mach0);
  if (r.h0_m) out->set_h0_m(*r.h0_m);
  if (r.command_mps2) out->set_command_mps2(*r.command_mps2);
  if (r.reward) out->set_reward(ToProto(*r.reward));
  if (r.action_mode) out->set_action_mode(ToProto(*r.action_mode));
  if (r.substeps) out->set_substeps(static_cast<uint32_t>(*r.substeps));
  if (r.aero_scale) {
    auto* scale = out->mutable_aero_scale();
    scale->Reserve(sim::kAeroCoefficientCount);
    for (double f : *r.aero_scale) scale->AddAlreadyReserved(f);
  }
  if (r.max_steps) out->set_max_steps(static_cast<uint32_t>(*r.max_steps));
  if (r.alpha_limit_deg) out->set_alpha_limit_deg(*r.alpha_limit_deg);
  if (r.reward_floor) out->set_reward_floor(*r.reward_floor);
  if (r.diverged_step_reward) out->set_diverged_step_reward(*r.diverged_step_reward);
}

void FillResolvedOptions(const sim::EpisodeConfig& config, v1::EpisodeOptions* out) {
  FillEpisodeOptions(sim::ResolvedRequest(config), out);
}

void FillResolvedOptions(const sim::EpisodeRequest& request, const sim::EpisodeConfig& config,
                         v1::EpisodeOptions* out) {
  sim::EpisodeRequest resolved = sim::ResolvedRequest(config);
  // The degree fields are the ones whose echo could differ from what was
  // sent (every other field is copied unchanged through the config).
  if (request.alpha0_deg) resolved.alpha0_deg = request.alpha0_deg;
  if (request.alpha_limit_deg) resolved.alpha_limit_deg = request.alpha_limit_deg;
  FillEpisodeOptions(resolved, out);
}

}  // namespace aeropilot::protocol
