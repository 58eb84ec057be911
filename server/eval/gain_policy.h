// What the evaluator scores: a map from the observation (alpha, Mach, h) to
// the three-loop gains, queried once per control step. Implementations must
// be safe to call from several threads at once.
#pragma once

#include <memory>
#include <string>

#include "server/eval/gain_table.h"
#include "server/sim/autopilot.h"

namespace aeropilot::eval {

class GainPolicy {
 public:
  virtual ~GainPolicy() = default;
  // alpha [rad], Mach, h [m] -> (K_DC, K_A, K_I, K_g).
  virtual sim::Gains GainsAt(double alpha, double mach, double h) const = 0;
  // A short label for results ("gains:1.2,0.01,5,-0.25", "baseline", ...).
  virtual std::string Label() const = 0;
};

class ConstantGainPolicy final : public GainPolicy {
 public:
  explicit ConstantGainPolicy(const sim::Gains& g) : gains_(g) {}
  sim::Gains GainsAt(double, double, double) const override { return gains_; }
  std::string Label() const override;

 private:
  sim::Gains gains_;
};

class GainTablePolicy final : public GainPolicy {
 public:
  GainTablePolicy(GainTable table, std::string label)
      : table_(std::move(table)), label_(std::move(label)) {}
  sim::Gains GainsAt(double alpha, double mach, double h) const override {
    return table_.At(alpha, mach, h);
  }
  std::string Label() const override { return label_; }
  const GainTable& table() const { return table_; }

 private:
  GainTable table_;
  std::string label_;
};

// The committed gain-scheduled baseline read from `csv_path`.
std::shared_ptr<const GainPolicy> LoadBaselinePolicy(const std::string& csv_path);

}  // namespace aeropilot::eval
