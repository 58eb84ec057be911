// The critics' regression loss on a mini-batch and its gradient: mean over
// the batch of 0.5 w_j (q_j - y_j)^2, with w the importance-sampling weights
// of prioritised replay, or all 1 when `w` is empty (the plain DDPG loss,
// computed by exactly the same operations as before the weights existed).
// Templated on the scalar so the gradient check can run it in double.
#pragma once

#include <Eigen/Core>

namespace aeropilot::ddpg {

// q, y: (1 x n); w: (1 x n) or empty. Writes d loss / d q to `dq` and returns
// the loss.
template <typename Matrix>
double CriticLoss(const Matrix& q, const Matrix& y, const Matrix& w, Matrix* dq) {
  using Scalar = typename Matrix::Scalar;
  const Scalar inv_n = Scalar(1) / static_cast<Scalar>(q.cols());
  if (w.size() == 0) {
    *dq = (q - y) * inv_n;
    return 0.5 * static_cast<double>((q - y).squaredNorm()) * inv_n;
  }
  *dq = ((q - y).array() * w.array()).matrix() * inv_n;
  return 0.5 * static_cast<double>(((q - y).array().square() * w.array()).sum()) * inv_n;
}

}  // namespace aeropilot::ddpg
