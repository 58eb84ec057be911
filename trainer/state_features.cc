#include "trainer/state_features.h"

#include <cmath>

namespace aeropilot::trainer {

void FullStateFeatures(const v1::State& s, float* out) {
  // Typical magnitudes over the envelope with stabilising gains: alpha up to
  // 20 deg, q ~ 1 rad/s, M in [2, 4], h in [6, 14] km, fin ~ 0.3 rad, fin rate
  // ~ 3 rad/s, a_z ~ 100 m/s^2, integrator ~ 1, episode time 2 s.
  const double raw[kFullStateFeatures] = {
      s.alpha() / 0.35,        s.q() / 1.0,          s.theta() / 0.35,
      (s.mach() - 3.0) / 1.0,  (s.h() - 10000.0) / 4000.0,
      s.delta() / 0.3,         s.delta_dot() / 3.0,  s.az() / 100.0,
      s.az_ref() / 100.0,      s.x_i() / 1.0,        s.t() / 2.0};
  for (int i = 0; i < kFullStateFeatures; ++i) {
    const double v = std::isfinite(raw[i]) ? raw[i] : 0.0;
    out[i] = static_cast<float>(std::fmax(-100.0, std::fmin(100.0, v)));
  }
}

}  // namespace aeropilot::trainer
