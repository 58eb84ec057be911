// A trainer checkpoint (docs/checkpoint-format.md) as a GainPolicy: the
// actor maps (alpha, M, h) to the gains. Fin-mode actors are refused (they
// are not gain policies).
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "server/eval/gain_policy.h"
#include "nn/policy.h"

namespace aeropilot::eval {

class CheckpointGainPolicy final : public GainPolicy {
 public:
  // Throws std::invalid_argument (fin-mode or malformed actor) or
  // std::runtime_error (unreadable file) with a message saying why.
  static std::shared_ptr<const CheckpointGainPolicy> FromBytes(std::string_view bytes,
                                                               std::string label);
  static std::shared_ptr<const CheckpointGainPolicy> FromFile(const std::string& path);

  sim::Gains GainsAt(double alpha, double mach, double h) const override;
  std::string Label() const override { return label_; }

 private:
  CheckpointGainPolicy(nn::Policy policy, std::string label);
  nn::Policy policy_;
  std::string label_;
};

}  // namespace aeropilot::eval
