#include "server/sim/action_space.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "server/sim/constants.h"

namespace aeropilot::sim {
namespace {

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
// The observation box: bounds far past anything a flying (not diverged)
// episode reaches (the envelope starts at |alpha0| <= 20 deg, M 2-4,
// 6-14 km; a_z of a stable loop stays within a few hundred m/s^2), so that
// learners and Gymnasium's checker see a finite box. The sim does not clip:
// a diverging state leaves the box and the episode terminates (non-finite,
// or past alpha_limit_deg); clients that promise observations inside the box
// apply their documented rule (Python: docs/python.md).
constexpr Dimension kAlphaObs = {"alpha", "rad", -kPi, kPi};
constexpr Dimension kMachObs = {"mach", "-", 0.0, 10.0};
constexpr Dimension kHeightObs = {"h", "m", 0.0, 50000.0};
constexpr Dimension kGainsObservation[] = {kAlphaObs, kMachObs, kHeightObs};
constexpr Dimension kFinObservation[] = {
    kAlphaObs, {"q", "rad/s", -100.0, 100.0}, kMachObs, kHeightObs,
    {"az", "m/s^2", -5000.0, 5000.0}, {"az_ref", "m/s^2", -5000.0, 5000.0},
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
