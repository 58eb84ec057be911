// The critics' weighted loss: its gradient through a critic network against
// finite differences, and the unweighted case unchanged.
#include <random>

#include <gtest/gtest.h>

#include "nn/mlp.h"
#include "trainer/ddpg/critic_loss.h"

namespace aeropilot::ddpg {
namespace {

using MlpD = nn::BasicMlp<double>;
using MatD = MlpD::Matrix;

double Loss(const MlpD& net, const MatD& x, const MatD& y, const MatD& w) {
  MlpD::Workspace ws;
  MatD dq;
  return CriticLoss(net.Forward(x, &ws), y, w, &dq);
}

TEST(CriticLoss, WeightedGradientMatchesFiniteDifferences) {
  std::mt19937_64 rng(7);
  nn::Mlp f({5, 16, 16, 1}, nn::OutputActivation::kLinear);
  f.Initialise(rng);
  MlpD net = nn::CastMlp<double>(f);
  std::uniform_real_distribution<double> u(-1, 1), pos(0.05, 1);
  const int n = 12;
  MatD x(5, n), y(1, n), w(1, n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < 5; ++i) x(i, j) = u(rng);
    y(0, j) = u(rng);
    w(0, j) = pos(rng);
  }
  MlpD::Workspace ws;
  MatD dq;
  CriticLoss(net.Forward(x, &ws), y, w, &dq);
  auto grads = MlpD::Parameters::ZerosLike(net.params());
  net.Backward(&ws, dq, &grads, nullptr);
  const double eps = 1e-6;
  int checked = 0;
  for (size_t l = 0; l < net.params().weights.size(); ++l) {
    MatD& wl = net.params().weights[l];
    for (int i = 0; i < wl.rows(); i += 3)
      for (int j = 0; j < wl.cols(); j += 2) {
        const double keep = wl(i, j);
        wl(i, j) = keep + eps;
        const double up = Loss(net, x, y, w);
        wl(i, j) = keep - eps;
        const double down = Loss(net, x, y, w);
        wl(i, j) = keep;
        EXPECT_NEAR(grads.weights[l](i, j), (up - down) / (2 * eps), 1e-7) << l << " " << i << " " << j;
        ++checked;
      }
    auto& bl = net.params().biases[l];
    for (int i = 0; i < bl.size(); ++i) {
      const double keep = bl(i);
      bl(i) = keep + eps;
      const double up = Loss(net, x, y, w);
      bl(i) = keep - eps;
      const double down = Loss(net, x, y, w);
      bl(i) = keep;
      EXPECT_NEAR(grads.biases[l](i), (up - down) / (2 * eps), 1e-7) << l << " b" << i;
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
}

TEST(CriticLoss, WeightsScaleEachSamplesTerm) {
  nn::MatrixF q(1, 3), y(1, 3), w(1, 3), dq;
  q << 1.0f, 2.0f, -1.0f;
  y << 0.0f, 0.0f, 1.0f;
  w << 1.0f, 0.5f, 0.25f;
  // mean of 0.5 w (q - y)^2 = (0.5 + 1 + 0.5) / 3
  EXPECT_NEAR(CriticLoss(q, y, w, &dq), 2.0 / 3.0, 1e-7);
  EXPECT_NEAR(dq(0, 0), 1.0 / 3, 1e-7);
  EXPECT_NEAR(dq(0, 1), 1.0 / 3, 1e-7);
  EXPECT_NEAR(dq(0, 2), -0.5 / 3, 1e-7);
  // No weights: the plain loss; all-one weights give the same bits.
  nn::MatrixF dq_plain, ones = nn::MatrixF::Ones(1, 3);
  EXPECT_NEAR(CriticLoss(q, y, nn::MatrixF(), &dq_plain), (0.5 + 2 + 2) / 3, 1e-7);
  CriticLoss(q, y, ones, &dq);
  EXPECT_EQ(dq, dq_plain);
}

}  // namespace
}  // namespace aeropilot::ddpg
