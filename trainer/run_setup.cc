#include "trainer/run_setup.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include "trainer/state_features.h"

namespace aeropilot::trainer {

namespace {

absl::Status Field(const std::string& field, const std::string& what) {
  return absl::InvalidArgumentError(field + ": " + what);
}

// The paper's normalisation constants by observation name (the gains mode's
// (alpha, M, h) / (20 deg, 4, 14000 m)); fin mode adds 1 rad/s for q and the
// 100 m/s^2 command for a_z and a_ref.
double DefaultScale(const std::string& name) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  static const std::map<std::string, double> scales = {
      {"alpha", 20.0 * kDeg}, {"q", 1.0},     {"mach", 4.0},
      {"h", 14000.0},         {"az", 100.0},  {"az_ref", 100.0}};
  const auto it = scales.find(name);
  return it == scales.end() ? NAN : it->second;
}

absl::StatusOr<nn::ObservationNormaliser> Normaliser(const ddpg::TrainerConfig& c,
                                                     const v1::SpaceSpec& observation) {
  const int n = observation.dims_size();
  if (!c.normalise) return nn::ObservationNormaliser::Identity(n);
  std::vector<double> offset = c.obs_offset, scale = c.obs_scale;
  if (offset.empty()) offset.assign(n, 0.0);
  if (scale.empty()) {
    for (const auto& d : observation.dims()) {
      scale.push_back(DefaultScale(d.name()));
      if (!std::isfinite(scale.back()))
        return Field("observation.scale",
                     "no default for the server's observation '" + d.name() + "'; set the scales");
    }
  }
  if (static_cast<int>(offset.size()) != n || static_cast<int>(scale.size()) != n)
    return Field("observation", "offset and scale need " + std::to_string(n) +
                                    " values (the server's observation has " + std::to_string(n) + ")");
  absl::StatusOr<nn::ObservationNormaliser> normaliser = nn::ObservationNormaliser::Create(offset, scale);
  if (!normaliser.ok()) return Field("observation", std::string(normaliser.status().message()));
  return normaliser;
}

absl::StatusOr<nn::ActionMap> ActionMap(const ddpg::TrainerConfig& c, const v1::SpaceSpec& action) {
  std::vector<nn::ActionDimension> dims;
  switch (c.action_map) {
    case ddpg::ActionMapKind::kPaper:
      // tanh(z) times the server's bounds: the paper's (3, 0.05, 100, 2), or +-30 deg of fin.
      for (const auto& d : action.dims()) dims.push_back({d.name(), d.low(), d.high(), nn::ActionScale::kLinear});
      break;
    case ddpg::ActionMapKind::kSignAware:
      // Each gain on its stabilising side (K_DC, K_A, K_I >= 0, K_g <= 0).
      if (c.env.action_mode != nn::ActionMode::kGains || action.dims_size() != 4)
        return Field("action_map", "sign_aware applies to the gains mode only");
      for (int i = 0; i < 4; ++i) {
        const auto& d = action.dims(i);
        dims.push_back({d.name(), i < 3 ? 0.0 : d.low(), i < 3 ? d.high() : 0.0, nn::ActionScale::kLinear});
      }
      break;
    case ddpg::ActionMapKind::kCustom:
      dims = c.action_map_custom;
      if (static_cast<int>(dims.size()) != action.dims_size())
        return Field("action_map", std::to_string(dims.size()) + " dimensions for the server's " +
                                       std::to_string(action.dims_size()) + " actions");
      for (int i = 0; i < action.dims_size(); ++i) {
        const auto& b = action.dims(i);
        if (dims[i].low < b.low() || dims[i].high > b.high())
          return Field("action_map[" + std::to_string(i) + "] (" + dims[i].name + ")",
                       "[" + std::to_string(dims[i].low) + ", " + std::to_string(dims[i].high) +
                           "] reaches past the server's bounds of " + b.name() + " [" +
                           std::to_string(b.low()) + ", " + std::to_string(b.high()) + "]");
      }
      break;
  }
  absl::StatusOr<nn::ActionMap> map = nn::ActionMap::Create(std::move(dims));
  if (!map.ok()) return Field("action_map", std::string(map.status().message()));
  return map;
}

v1::EpisodeOptions EpisodeOptions(const ddpg::TrainerConfig& c, int max_steps) {
  v1::EpisodeOptions o;
  o.set_reward(c.env.reward == ddpg::RewardVariant::kUnshaped ? v1::REWARD_VARIANT_UNSHAPED
                                                              : v1::REWARD_VARIANT_SHAPED);
  o.set_action_mode(c.env.action_mode == nn::ActionMode::kFin ? v1::ACTION_MODE_FIN
                                                              : v1::ACTION_MODE_GAINS);
  o.set_substeps(static_cast<uint32_t>(c.env.substeps));
  o.set_max_steps(static_cast<uint32_t>(max_steps));
  o.set_command_mps2(c.env.command_mps2);
  if (c.env.initial == ddpg::InitialState::kFixed) {
    o.set_alpha0_deg(c.env.alpha0_deg);
    o.set_mach0(c.env.mach0);
    o.set_h0_m(c.env.h0_m);
  }
  o.set_alpha_limit_deg(c.divergence_alpha_deg);
  // No floor without a penalty (the rule as the trainer always applied it).
  if (c.divergence_penalty_per_step != 0.0) o.set_reward_floor(-c.divergence_penalty_per_step);
  o.set_diverged_step_reward(-c.divergence_penalty_per_step);
  return o;
}

}  // namespace

std::string ConfigFieldOfOption(const std::string& option) {
  static const std::map<std::string, std::string> fields = {
      {"seed", "seed"},
      {"alpha0_deg", "env.alpha0_deg"},
      {"mach0", "env.mach0"},
      {"h0_m", "env.h0_m"},
      {"command_mps2", "env.command_mps2"},
      {"reward", "env.reward"},
      {"action_mode", "env.action_mode"},
      {"substeps", "env.substeps"},
      {"max_steps", "env.max_steps"},
      {"alpha_limit_deg", "divergence.alpha_max_deg"},
      {"reward_floor", "divergence.penalty_per_step"},
      {"diverged_step_reward", "divergence.penalty_per_step"}};
  const auto it = fields.find(option);
  return it == fields.end() ? "" : it->second;
}

absl::StatusOr<RunSetup> ResolveRunSetup(const ddpg::TrainerConfig& c, const v1::GetSpecResponse& spec) {
  const bool fin = c.env.action_mode == nn::ActionMode::kFin;
  const v1::SpaceSpec& observation = fin ? spec.observation_fin() : spec.observation_gains();
  const v1::SpaceSpec& action = fin ? spec.action_fin() : spec.action_gains();
  if (observation.dims_size() == 0 || action.dims_size() == 0)
    return absl::FailedPreconditionError("env server: GetSpec has no " +
                                         std::string(nn::ActionModeName(c.env.action_mode)) +
                                         "-mode observation or action space");
  RunSetup s;
  s.observation_size = observation.dims_size();
  s.action_size = action.dims_size();
  s.critic_observation_size =
      c.critic_observation == ddpg::CriticObservation::kFullState ? kFullStateFeatures : s.observation_size;
  s.max_steps = c.env.max_steps.value_or(static_cast<int>(spec.episode_steps()));
  if (s.max_steps <= 0 || s.max_steps % c.action_repeat != 0)
    return Field("agent.action_repeat",
                 std::to_string(c.action_repeat) + " does not divide env.max_steps " +
                     std::to_string(s.max_steps) +
                     " (a truncated decision would bootstrap with the wrong discount)");
  absl::StatusOr<nn::ObservationNormaliser> normaliser = Normaliser(c, observation);
  if (!normaliser.ok()) return normaliser.status();
  s.normaliser = *std::move(normaliser);
  absl::StatusOr<nn::ActionMap> map = ActionMap(c, action);
  if (!map.ok()) return map.status();
  s.action_map = *std::move(map);
  if (!c.initial_gains.empty() && static_cast<int>(c.initial_gains.size()) != s.action_size)
    return Field("network.initial_gains", "need " + std::to_string(s.action_size) + " values");
  if (c.noise.sigma.size() != 1 && static_cast<int>(c.noise.sigma.size()) != s.action_size)
    return Field("noise.sigma", "need 1 or " + std::to_string(s.action_size) + " values");

  s.agent = c.agent;
  s.agent.obs_size = s.observation_size;
  s.agent.action_size = s.action_size;
  s.agent.critic_obs_size = s.critic_observation_size;
  // The learning rates move over the updates the run will make: one per
  // control step (times updates_per_step) once the warm-up's steps are in.
  const double planned_steps = static_cast<double>(c.episodes) * s.max_steps - static_cast<double>(c.warmup_steps);
  s.agent.learning_rate_schedule.horizon_updates =
      static_cast<int64_t>(std::max(0.0, planned_steps) * c.updates_per_step);
  if (!c.initial_gains.empty()) {
    s.agent.initial_u.clear();
    for (int i = 0; i < s.action_size; ++i) s.agent.initial_u.push_back(s.action_map.Unmap(i, c.initial_gains[i]));
  }
  if (!c.pretrain_table.empty()) {
    std::vector<std::string> names;
    for (const auto& d : observation.dims()) names.push_back(d.name());
    absl::StatusOr<GainTable> table = ReadGainTable(c.pretrain_table, names, s.normaliser, s.action_map);
    if (!table.ok()) return table.status();
    s.pretrain = *std::move(table);
  }
  s.episode_options = EpisodeOptions(c, s.max_steps);
  return s;
}

absl::StatusOr<v1::GetSpecResponse> FetchSpec(EnvSession& session) {
  v1::SessionRequest request;
  request.mutable_spec();
  v1::SessionResponse response;
  if (absl::Status s = session.Call(&request, &response); !s.ok())
    return absl::Status(s.code(), "GetSpec: " + std::string(s.message()));
  if (!response.has_spec()) return absl::InternalError("GetSpec: the env server answered another kind");
  return std::move(*response.mutable_spec());
}

absl::Status CheckEpisodeOptions(EnvSession& session, const v1::EpisodeOptions& options) {
  v1::SessionRequest request;
  *request.mutable_reset()->add_episodes()->mutable_options() = options;
  v1::SessionResponse response;
  if (absl::Status s = session.Call(&request, &response); !s.ok()) {
    if (!session.is_open()) return s;
    // "episodes[0].options.<option>: ..." from the server.
    const std::string message(s.message());
    std::string field = "env";
    const size_t at = message.find("options.");
    if (at != std::string::npos) {
      const size_t begin = at + 8;
      const size_t end = message.find_first_of(":[ ", begin);
      const std::string named = ConfigFieldOfOption(message.substr(begin, end - begin));
      if (!named.empty()) field = named;
    }
    return absl::InvalidArgumentError(field + ": the env server refuses the run's episode options: " +
                                      message);
  }
  v1::SessionRequest close;
  for (const auto& e : response.reset().episodes()) close.mutable_close()->add_episode_ids(e.episode_id());
  if (absl::Status s = session.Call(&close, &response); !s.ok())
    return absl::Status(s.code(), "closing the checked episode: " + std::string(s.message()));
  return absl::OkStatus();
}

}  // namespace aeropilot::trainer
