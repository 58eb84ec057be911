#include "server/env/convert.h"

#include <array>
#include <cmath>

#include "server/sim/action_space.h"
#include "server/sim/constants.h"

#ifndef AEROPILOT_VERSION
#define AEROPILOT_VERSION "unknown"
#endif

namespace aeropilot::env {

std::string ToEpisodeRequest(const v1::EpisodeOptions& o, const std::string& prefix,
                             sim::EpisodeRequest* out) {
  *out = sim::EpisodeRequest{};
  if (o.has_seed()) out->seed = o.seed();
  if (o.has_alpha0_deg()) out->alpha0_deg = o.alpha0_deg();
  if (o.has_mach0()) out->mach0 = o.mach0();
  if (o.has_h0_m()) out->h0_m = o.h0_m();
  if (o.has_command_mps2()) out->command_mps2 = o.command_mps2();
  switch (o.reward()) {
    case v1::REWARD_VARIANT_UNSPECIFIED: break;
    case v1::REWARD_VARIANT_SHAPED: out->reward = sim::RewardVariant::kShaped; break;
    case v1::REWARD_VARIANT_UNSHAPED: out->reward = sim::RewardVariant::kUnshaped; break;
    default:
      return prefix + "reward: " + std::to_string(o.reward()) +
             " is not a RewardVariant (0 unspecified, 1 shaped, 2 unshaped)";
  }
  switch (o.action_mode()) {
    case v1::ACTION_MODE_UNSPECIFIED: break;
    case v1::ACTION_MODE_GAINS: out->action_mode = sim::ActionMode::kGains; break;
    case v1::ACTION_MODE_FIN: out->action_mode = sim::ActionMode::kFin; break;
    default:
      return prefix + "action_mode: " + std::to_string(o.action_mode()) +
             " is not an ActionMode (0 unspecified, 1 gains, 2 fin)";
  }
  if (o.has_substeps()) out->substeps = o.substeps();
  if (o.has_max_steps()) out->max_steps = o.max_steps();
  if (o.has_alpha_limit_deg()) out->alpha_limit_deg = o.alpha_limit_deg();
  if (o.has_reward_floor()) out->reward_floor = o.reward_floor();
  if (o.has_diverged_step_reward()) out->diverged_step_reward = o.diverged_step_reward();
  if (o.aero_scale_size() != 0) {
    if (o.aero_scale_size() != sim::kAeroCoefficientCount) {
      return prefix + "aero_scale: " + std::to_string(o.aero_scale_size()) +
             " factors given, expected 0 or " + std::to_string(sim::kAeroCoefficientCount) +
             " (a_a a_n b_n c_n d_n a_m b_m c_m d_m)";
    }
    sim::AeroScale scale;
    for (int i = 0; i < sim::kAeroCoefficientCount; ++i) scale[i] = o.aero_scale(i);
    out->aero_scale = scale;
  }
  const std::string why = sim::ValidateEpisodeRequest(*out);
  if (!why.empty()) return prefix + why;
  return {};
}

namespace {

// A value in degrees that converts back to exactly `rad`, so that options
// echoed from a drawn start reproduce it bit for bit when resubmitted.
double RoundTripDegrees(double rad) {
  const double deg = rad * sim::kRadToDeg;
  double up = deg, down = deg;
  for (int i = 0; i < 8; ++i) {
    if (up * sim::kDegToRad == rad) return up;
    if (down * sim::kDegToRad == rad) return down;
    up = std::nextafter(up, HUGE_VAL);
    down = std::nextafter(down, -HUGE_VAL);
  }
  return deg;
}

}  // namespace

void FillResolvedOptions(const sim::EpisodeRequest& request, const sim::EpisodeConfig& config,
                         v1::EpisodeOptions* out) {
  out->set_seed(config.seed);
  out->set_alpha0_deg(request.alpha0_deg ? *request.alpha0_deg
                                         : RoundTripDegrees(config.alpha0_rad));
  out->set_mach0(config.mach0);
  out->set_h0_m(config.h0_m);
  out->set_command_mps2(config.command_mps2);
  out->set_reward(config.reward == sim::RewardVariant::kShaped ? v1::REWARD_VARIANT_SHAPED
                                                               : v1::REWARD_VARIANT_UNSHAPED);
  out->set_action_mode(config.action_mode == sim::ActionMode::kGains ? v1::ACTION_MODE_GAINS
                                                                     : v1::ACTION_MODE_FIN);
  out->set_substeps(static_cast<uint32_t>(config.substeps));
  auto* scale = out->mutable_aero_scale();
  scale->Clear();
  scale->Reserve(sim::kAeroCoefficientCount);
  for (double f : config.aero_scale) scale->AddAlreadyReserved(f);
  out->set_max_steps(static_cast<uint32_t>(config.max_steps));
  // Echoed as requested (exact); unset limits stay unset: "none".
  if (request.alpha_limit_deg) out->set_alpha_limit_deg(*request.alpha_limit_deg);
  if (request.reward_floor) out->set_reward_floor(*request.reward_floor);
  out->set_diverged_step_reward(config.diverged_step_reward);
}

void FillState(const sim::EpisodeSnapshot& s, v1::State* out) {
  out->set_t(s.t);
  out->set_alpha(s.alpha);
  out->set_q(s.q);
  out->set_theta(s.theta);
  out->set_mach(s.mach);
  out->set_h(s.h);
  out->set_delta(s.delta);
  out->set_delta_dot(s.delta_dot);
  out->set_az(s.az);
  out->set_az_ref(s.az_ref);
  out->set_x_i(s.x_i);
  out->set_az_cmd(s.az_cmd);
  out->set_step(static_cast<uint32_t>(s.step));
}

void FillResult(uint64_t episode_id, const sim::Episode& episode, const sim::StepOutcome& outcome,
                v1::EpisodeResult* out) {
  out->set_episode_id(episode_id);
  std::array<double, sim::kMaxObservationSize> obs{};
  const int n = episode.Observe(obs);
  auto* o = out->mutable_observation();
  o->Clear();
  o->Reserve(n);
  for (int i = 0; i < n; ++i) o->AddAlreadyReserved(obs[i]);
  out->set_reward(outcome.reward);
  out->set_terminated(outcome.terminated);
  out->set_truncated(outcome.truncated);
  FillState(episode.Snapshot(), out->mutable_state());
}

namespace {

void FillSpace(std::span<const sim::Dimension> dims, v1::SpaceSpec* out) {
  for (const auto& d : dims) {
    auto* b = out->add_dims();
    b->set_name(d.name);
    b->set_unit(d.unit);
    b->set_low(d.low);
    b->set_high(d.high);
  }
}

}  // namespace

v1::GetSpecResponse BuildSpec(const EnvLimits& limits) {
  v1::GetSpecResponse spec;
  FillSpace(sim::ObservationSpace(sim::ActionMode::kGains), spec.mutable_observation_gains());
  FillSpace(sim::ActionSpace(sim::ActionMode::kGains), spec.mutable_action_gains());
  FillSpace(sim::ObservationSpace(sim::ActionMode::kFin), spec.mutable_observation_fin());
  FillSpace(sim::ActionSpace(sim::ActionMode::kFin), spec.mutable_action_fin());
  spec.set_dt(sim::kControlDt);
  spec.set_episode_steps(sim::kEpisodeSteps);
  for (const auto& def : sim::EpisodeOptionDefs()) {
    auto* o = spec.add_options();
    o->set_name(def.name);
    o->set_unit(def.unit);
    o->set_description(def.description);
    o->set_default_value(def.default_value);
    o->set_min(def.min);
    o->set_max(def.max);
  }
  auto* l = spec.mutable_limits();
  l->set_max_episodes_per_server(limits.max_episodes);
  l->set_max_episodes_per_session(limits.max_episodes_per_session);
  l->set_max_batch(limits.max_batch);
  l->set_idle_expiry_s(limits.idle_expiry_s);
  l->set_max_message_bytes(limits.max_message_bytes);
  spec.set_server_version(AEROPILOT_VERSION);
  return spec;
}

}  // namespace aeropilot::env
