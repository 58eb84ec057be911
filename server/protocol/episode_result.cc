#include "server/protocol/episode_result.h"

#include <array>

#include "server/sim/action_space.h"

namespace aeropilot::protocol {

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

}  // namespace aeropilot::protocol
