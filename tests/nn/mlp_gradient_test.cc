// Finite-difference checks of the written-out backward pass, in float64.
#include <random>

#include <gtest/gtest.h>

#include "nn/mlp.h"

namespace aeropilot::nn {
namespace {

using MlpD = BasicMlp<double>;
using MatD = MlpD::Matrix;

// L = sum(c .* y(x)): dL/dy = c.
double Loss(const MlpD& net, const MatD& x, const MatD& c) {
  MlpD::Workspace ws;
  return (net.Forward(x, &ws).array() * c.array()).sum();
}

void CheckGradients(OutputActivation out, std::vector<int> sizes) {
  std::mt19937_64 rng(7);
  BasicMlp<float> f(sizes, out);
  f.Initialise(rng);
  MlpD net = CastMlp<double>(f);
  for (auto& b : net.params().biases) b.setRandom();  // nonzero biases exercise their gradient
  const int batch = 5;
  MatD x = MatD::Random(sizes.front(), batch);
  MatD c = MatD::Random(sizes.back(), batch);

  MlpD::Workspace ws;
  net.Forward(x, &ws);
  auto grads = MlpD::Parameters::ZerosLike(net.params());
  MatD dx;
  net.Backward(&ws, c, &grads, &dx);

  const double eps = 1e-6;
  for (int l = 0; l < net.num_layers(); ++l) {
    auto& w = net.params().weights[l];
    for (int i = 0; i < w.rows(); i += 3)
      for (int j = 0; j < w.cols(); j += 2) {
        const double keep = w(i, j);
        w(i, j) = keep + eps;
        const double up = Loss(net, x, c);
        w(i, j) = keep - eps;
        const double down = Loss(net, x, c);
        w(i, j) = keep;
        EXPECT_NEAR(grads.weights[l](i, j), (up - down) / (2 * eps), 1e-6) << "w" << l << "(" << i << "," << j << ")";
      }
    auto& b = net.params().biases[l];
    for (int i = 0; i < b.size(); ++i) {
      const double keep = b(i);
      b(i) = keep + eps;
      const double up = Loss(net, x, c);
      b(i) = keep - eps;
      const double down = Loss(net, x, c);
      b(i) = keep;
      EXPECT_NEAR(grads.biases[l](i), (up - down) / (2 * eps), 1e-6) << "b" << l << "(" << i << ")";
    }
  }
  for (int i = 0; i < x.rows(); ++i)
    for (int j = 0; j < x.cols(); ++j) {
      const double keep = x(i, j);
      x(i, j) = keep + eps;
      const double up = Loss(net, x, c);
      x(i, j) = keep - eps;
      const double down = Loss(net, x, c);
      x(i, j) = keep;
      EXPECT_NEAR(dx(i, j), (up - down) / (2 * eps), 1e-6) << "dx(" << i << "," << j << ")";
    }
}

TEST(MlpGradient, ActorShapeWithTanhOutputMatchesFiniteDifferences) {
  CheckGradients(OutputActivation::kTanh, {3, 64, 64, 4});
}

TEST(MlpGradient, CriticShapeWithLinearOutputMatchesFiniteDifferences) {
  CheckGradients(OutputActivation::kLinear, {7, 64, 64, 1});
}

TEST(MlpGradient, GradientsAccumulateAcrossCalls) {
  std::mt19937_64 rng(3);
  Mlp net({2, 8, 1}, OutputActivation::kLinear);
  net.Initialise(rng);
  MatrixF x = MatrixF::Random(2, 4), dy = MatrixF::Ones(1, 4);
  Mlp::Workspace ws;
  auto once = Parameters::ZerosLike(net.params()), twice = Parameters::ZerosLike(net.params());
  net.Forward(x, &ws);
  net.Backward(&ws, dy, &once, nullptr);
  net.Forward(x, &ws);
  net.Backward(&ws, dy, &twice, nullptr);
  net.Forward(x, &ws);
  net.Backward(&ws, dy, &twice, nullptr);
  EXPECT_TRUE(twice.weights[0].isApprox(2.0f * once.weights[0]));
}

TEST(MlpGradient, SoftUpdateBlendsParameters) {
  std::mt19937_64 rng(5);
  Mlp a({2, 3, 1}, OutputActivation::kLinear), b({2, 3, 1}, OutputActivation::kLinear);
  a.Initialise(rng);
  b.Initialise(rng);
  const MatrixF wa = a.params().weights[0], wb = b.params().weights[0];
  b.SoftUpdateFrom(a, 0.25f);
  EXPECT_TRUE(b.params().weights[0].isApprox(0.25f * wa + 0.75f * wb));
}

}  // namespace
}  // namespace aeropilot::nn
