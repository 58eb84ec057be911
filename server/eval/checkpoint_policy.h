// A trainer checkpoint (docs/checkpoint-format.md) as a GainPolicy: the
// actor maps the gains-mode observation (alpha, M, h) to the gains, each
// decision held for the checkpoint's own decision interval. Fin-mode actors
// are refused (they are not gain policies).
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "nn/policy.h"
#include "server/eval/gain_policy.h"

namespace aeropilot::eval {

class CheckpointGainPolicy final : public GainPolicy {
 public:
  // INVALID_ARGUMENT for a malformed or fin-mode actor, RESOURCE_EXHAUSTED
  // for one over `limits`; the message says why.
  static absl::StatusOr<std::shared_ptr<const CheckpointGainPolicy>> FromBytes(
      std::string_view bytes, std::string label, const nn::CheckpointLimits& limits);

  sim::Gains GainsFor(std::span<const double> observation) const override;
  int decision_interval() const override { return policy_.decision_interval(); }
  std::string Label() const override { return label_; }

 private:
  CheckpointGainPolicy(nn::Policy policy, std::string label)
      : policy_(std::move(policy)), label_(std::move(label)) {}
  static absl::StatusOr<std::shared_ptr<const CheckpointGainPolicy>> FromPolicy(
      absl::StatusOr<nn::Policy> policy, std::string label);

  nn::Policy policy_;
  std::string label_;
};

}  // namespace aeropilot::eval
