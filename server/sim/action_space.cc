#include "server/sim/action_space.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "server/sim/constants.h"

namespace aeropilot::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Paper Table "Normalisation constants": the actor's tanh output times these.
constexpr Dimension kGainsAction[] = {
    {"K_DC", "-", -3.0, 3.0},
    {"K_A", "s^2/m", -0.05, 0.05},
    {"K_I", "1/s", -100.0, 100.0},
    {"K_g", "s", -2.0, 2.0},
};
constexpr Dimension kFinAction[] = {
    {"delta_c", "rad", -kFinCommandMaxRad, kFinCommandMaxRad},
};
constexpr Dimension kGainsObservation[] = {
    {"alpha", "rad", -kInf, kInf},
    {"mach", "-", -kInf, kInf},
    {"h", "m", -kInf, kInf},
};
constexpr Dimension kFinObservation[] = {
    {"alpha", "rad", -kInf, kInf}, {"q", "rad/s", -kInf, kInf},
    {"mach", "-", -kInf, kInf},    {"h", "m", -kInf, kInf},
    {"az", "m/s^2", -kInf, kInf},  {"az_ref", "m/s^2", -kInf, kInf},
};

}  // namespace

std::span<const Dimension> ActionSpace(ActionMode mode) {
  if (mode == ActionMode::kFin) return kFinAction;
  return kGainsAction;
}

std::span<const Dimension> ObservationSpace(ActionMode mode) {
  if (mode == ActionMode::kFin) return kFinObservation;
  return kGainsObservation;
}

absl::Status ValidateAction(ActionMode mode, std::span<const double> action) {
  const auto space = ActionSpace(mode);
  // The stream is built only on the error paths: this runs on every step.
  if (action.size() != space.size()) {
    std::ostringstream s;
    s << "action: expected " << space.size() << " values ("
      << (mode == ActionMode::kFin ? "delta_c" : "K_DC, K_A, K_I, K_g") << "), got "
      << action.size();
    return absl::InvalidArgumentError(s.str());
  }
  for (size_t i = 0; i < action.size(); ++i) {
    if (!std::isfinite(action[i])) {
      std::ostringstream s;
      s << "action[" << i << "] (" << space[i].name << "): must be finite, got " << action[i];
      return absl::InvalidArgumentError(s.str());
    }
  }
  return absl::OkStatus();
}

}  // namespace aeropilot::sim
