// What the evaluator scores: a map from the gains-mode observation of
// sim::Episode (alpha [rad], M, h [m]) to the three-loop gains, queried once
// per decision and held for decision_interval() control steps.
// Implementations must be safe to call from several threads at once.
#pragma once

#include <memory>
#include <span>
#include <string>

#include "absl/status/statusor.h"
#include "server/eval/gain_table.h"
#include "server/sim/autopilot.h"

namespace aeropilot::eval {

class GainPolicy {
 public:
  virtual ~GainPolicy() = default;
  // `observation` is what sim::Episode::Observe writes in gains mode
  // (sim::kGainsObservationSize entries) -> (K_DC, K_A, K_I, K_g).
  virtual sim::Gains GainsFor(std::span<const double> observation) const = 0;
  // Control steps each decision is held (>= 1): a checkpoint's own interval;
  // 1 for gains that do not depend on when they are asked.
  virtual int decision_interval() const { return 1; }
  // A short label for results ("gains:1.2,0.01,5,-0.25", "baseline", ...).
  virtual std::string Label() const = 0;
};

class ConstantGainPolicy final : public GainPolicy {
 public:
  explicit ConstantGainPolicy(const sim::Gains& g) : gains_(g) {}
  sim::Gains GainsFor(std::span<const double>) const override { return gains_; }
  std::string Label() const override;

 private:
  sim::Gains gains_;
};

class GainTablePolicy final : public GainPolicy {
 public:
  GainTablePolicy(GainTable table, std::string label)
      : table_(std::move(table)), label_(std::move(label)) {}
  sim::Gains GainsFor(std::span<const double> observation) const override {
    return table_.At(observation[0], observation[1], observation[2]);
  }
  std::string Label() const override { return label_; }
  const GainTable& table() const { return table_; }

 private:
  GainTable table_;
  std::string label_;
};

// The committed gain-scheduled baseline read from `csv_path` (NOT_FOUND if
// unreadable, INVALID_ARGUMENT naming the line if malformed).
absl::StatusOr<std::shared_ptr<const GainPolicy>> LoadBaselinePolicy(const std::string& csv_path);

}  // namespace aeropilot::eval
