// What a full-state critic sees: the simulator state of EpisodeResult.state,
// scaled to order one. The actor never sees these (it keeps (alpha, M, h)).
#pragma once

#include "aeropilot/v1/env.pb.h"

namespace aeropilot::trainer {

inline constexpr int kFullStateFeatures = 11;

// (alpha, q, theta, M, h, delta, delta_dot, a_z, a_ref, x_I, t), each centred
// and divided by a typical magnitude; non-finite entries become 0 (a
// terminal transition's features are never bootstrapped from).
void FullStateFeatures(const v1::State& state, float* out);

}  // namespace aeropilot::trainer
