// Maps the actor's tanh output u in [-1, 1] to a physical action, one
// dimension at a time: linearly or logarithmically from `low` (u = -1) to
// `high` (u = +1). The paper's map "tanh x (3, 0.05, 100, 2)" is the linear
// map from -max to +max; the sign-aware map keeps each gain on its
// stabilising side (K_DC, K_A, K_I >= 0, K_g <= 0).
#pragma once

#include <span>
#include <string>
#include <vector>

#include <absl/status/statusor.h>
#include <nlohmann/json.hpp>

namespace aeropilot::nn {

enum class ActionScale { kLinear, kLog };

struct ActionDimension {
  std::string name;
  double low = -1.0;
  double high = 1.0;
  // kLog needs low and high nonzero and of the same sign; |a| is then
  // geometric in u.
  ActionScale scale = ActionScale::kLinear;
};

class ActionMap {
 public:
  ActionMap() = default;
  // Fails (InvalidArgument, naming the dimension) if its bounds are bad.
  static absl::StatusOr<ActionMap> Create(std::vector<ActionDimension> dims);

  // The paper's gains map: (K_DC, K_A, K_I, K_g) = tanh(z) * (3, 0.05, 100, 2).
  static ActionMap PaperGains();
  // Sign-aware linear map: [0, 3], [0, 0.05], [0, 100], [-2, 0].
  static ActionMap SignAwareGains();
  // Fin mode: delta_c in [-30, 30] deg, in radians.
  static ActionMap Fin();

  int size() const { return static_cast<int>(dims_.size()); }
  const std::vector<ActionDimension>& dims() const { return dims_; }

  // u is clamped to [-1, 1] first.
  double Map(int i, double u) const;
  // The u in [-1, 1] whose Map is the nearest representable action to `a`.
  double Unmap(int i, double a) const;

  nlohmann::json ToJson() const;
  // Fails (InvalidArgument, naming the field) on malformed input.
  static absl::StatusOr<ActionMap> FromJson(const nlohmann::json& j);

 private:
  explicit ActionMap(std::vector<ActionDimension> dims) : dims_(std::move(dims)) {}

  std::vector<ActionDimension> dims_;
};

}  // namespace aeropilot::nn
