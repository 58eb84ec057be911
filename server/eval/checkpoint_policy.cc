#include "server/eval/checkpoint_policy.h"

#include <stdexcept>

namespace aeropilot::eval {

CheckpointGainPolicy::CheckpointGainPolicy(nn::Policy policy, std::string label)
    : policy_(std::move(policy)), label_(std::move(label)) {
  if (policy_.action_mode() != "gains" || policy_.action_size() != 4 ||
      policy_.observation_size() != 3) {
    throw std::invalid_argument("actor is in action mode '" + policy_.action_mode() +
                                "'; only gains-mode actors (3 observations, 4 gains) are "
                                "policies the evaluator can score");
  }
}

std::shared_ptr<const CheckpointGainPolicy> CheckpointGainPolicy::FromBytes(std::string_view bytes,
                                                                            std::string label) {
  return std::shared_ptr<const CheckpointGainPolicy>(
      new CheckpointGainPolicy(nn::Policy::FromBytes(bytes), std::move(label)));
}

std::shared_ptr<const CheckpointGainPolicy> CheckpointGainPolicy::FromFile(const std::string& path) {
  return std::shared_ptr<const CheckpointGainPolicy>(
      new CheckpointGainPolicy(nn::Policy::Load(path), path));
}

sim::Gains CheckpointGainPolicy::GainsAt(double alpha, double mach, double h) const {
  const double obs[3] = {alpha, mach, h};
  const std::vector<double> a = policy_.Act(obs);
  return sim::Gains::FromArray(a.data());
}

}  // namespace aeropilot::eval
