#include "server/eval/checkpoint_policy.h"

#include "server/sim/observation.h"

namespace aeropilot::eval {

absl::StatusOr<std::shared_ptr<const CheckpointGainPolicy>> CheckpointGainPolicy::FromPolicy(
    absl::StatusOr<nn::Policy> policy, std::string label) {
  if (!policy.ok()) return policy.status();
  if (policy->action_mode() != nn::ActionMode::kGains || policy->action_size() != 4 ||
      policy->observation_size() != sim::kGainsObservationSize) {
    return absl::InvalidArgumentError(
        "actor is in action mode '" + std::string(nn::ActionModeName(policy->action_mode())) +
        "'; only gains-mode actors (3 observations, 4 gains) are policies the evaluator can "
        "score");
  }
  return std::shared_ptr<const CheckpointGainPolicy>(
      new CheckpointGainPolicy(*std::move(policy), std::move(label)));
}

absl::StatusOr<std::shared_ptr<const CheckpointGainPolicy>> CheckpointGainPolicy::FromBytes(
    std::string_view bytes, std::string label, const nn::CheckpointLimits& limits) {
  return FromPolicy(nn::Policy::FromBytes(bytes, limits), std::move(label));
}

sim::Gains CheckpointGainPolicy::GainsFor(std::span<const double> observation) const {
  const std::vector<double> a = policy_.Act(observation);
  return sim::Gains::FromArray(a.data());
}

}  // namespace aeropilot::eval
