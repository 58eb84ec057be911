#include "server/sim/observation.h"

namespace aeropilot::sim {

GainsObservation ObserveGains(const PlantState& x) { return {x[kAlpha], x[kMach], x[kH]}; }

int Observe(ActionMode mode, const PlantState& x, double az, double az_ref,
            std::span<double> out) {
  if (mode == ActionMode::kGains) {
    const GainsObservation g = ObserveGains(x);
    for (int i = 0; i < kGainsObservationSize; ++i) out[i] = g[i];
    return kGainsObservationSize;
  }
  out[0] = x[kAlpha];
  out[1] = x[kQ];
  out[2] = x[kMach];
  out[3] = x[kH];
  out[4] = az;
  out[5] = az_ref;
  return 6;
}

}  // namespace aeropilot::sim
