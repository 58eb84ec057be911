// Adam against a hand computation, with MATLAB's L2 and per-tensor clipping.
#include <cmath>

#include <gtest/gtest.h>

#include "nn/adam.h"

namespace aeropilot::nn {
namespace {

Parameters OneLayer(float w0, float w1, float b0) {
  Parameters p;
  p.weights.push_back(MatrixF(1, 2));
  p.weights[0] << w0, w1;
  p.biases.push_back(VectorF(1));
  p.biases[0] << b0;
  return p;
}

TEST(Adam, TwoStepsMatchHandComputation) {
  Parameters p = OneLayer(1.0f, -2.0f, 0.5f);
  AdamOptions o;
  o.learning_rate = 0.1;
  Adam adam(p, o);
  // Hand computation for one scalar with gradients g1, g2.
  auto hand = [&](double x, double g1, double g2) {
    double m = 0, v = 0;
    for (int t = 1; t <= 2; ++t) {
      const double g = t == 1 ? g1 : g2;
      m = 0.9 * m + 0.1 * g;
      v = 0.999 * v + 0.001 * g * g;
      const double mh = m / (1 - std::pow(0.9, t)), vh = v / (1 - std::pow(0.999, t));
      x -= 0.1 * mh / (std::sqrt(vh) + 1e-8);
    }
    return x;
  };
  Parameters g = OneLayer(0.3f, -0.2f, 0.05f);
  adam.Step(&p, &g);
  g = OneLayer(-0.1f, 0.4f, 0.02f);
  adam.Step(&p, &g);
  EXPECT_NEAR(p.weights[0](0, 0), hand(1.0, 0.3, -0.1), 1e-6);
  EXPECT_NEAR(p.weights[0](0, 1), hand(-2.0, -0.2, 0.4), 1e-6);
  EXPECT_NEAR(p.biases[0](0), hand(0.5, 0.05, 0.02), 1e-6);
  EXPECT_EQ(adam.step_count(), 2);
}

TEST(Adam, L2AppliesToWeightsOnlyAndClippingPerTensor) {
  Parameters p = OneLayer(2.0f, 0.0f, 3.0f);
  AdamOptions o;
  o.learning_rate = 0.01;
  o.l2 = 0.5;
  o.grad_clip_norm = 1.0;
  Adam adam(p, o);
  Parameters g = OneLayer(3.0f, 4.0f, 0.0f);
  adam.Step(&p, &g);
  // Weight gradient (3, 4) + 0.5 * (2, 0) = (4, 4), norm 5.66 -> clipped to norm 1.
  EXPECT_NEAR(g.weights[0](0, 0), 4.0 / std::sqrt(32.0), 1e-6);
  EXPECT_NEAR(g.weights[0](0, 1), 4.0 / std::sqrt(32.0), 1e-6);
  // The bias is not regularised: zero gradient, no move.
  EXPECT_FLOAT_EQ(g.biases[0](0), 0.0f);
  EXPECT_FLOAT_EQ(p.biases[0](0), 3.0f);
  // First Adam step moves each weight by lr * sign(g) (bias-corrected m / sqrt(v)).
  EXPECT_NEAR(p.weights[0](0, 0), 2.0 - 0.01, 1e-6);
  EXPECT_NEAR(p.weights[0](0, 1), 0.0 - 0.01, 1e-6);
}

TEST(Adam, MinimisesAQuadratic) {
  Parameters p = OneLayer(5.0f, -3.0f, 1.0f);
  AdamOptions o;
  o.learning_rate = 0.05;
  Adam adam(p, o);
  for (int i = 0; i < 2000; ++i) {
    Parameters g = p;  // gradient of 0.5 |p|^2
    adam.Step(&p, &g);
  }
  EXPECT_LT(std::abs(p.weights[0](0, 0)), 1e-2);
  EXPECT_LT(std::abs(p.biases[0](0)), 1e-2);
}

}  // namespace
}  // namespace aeropilot::nn
