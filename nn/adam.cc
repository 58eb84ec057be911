#include "nn/adam.h"

#include <cmath>

namespace aeropilot::nn {

Adam::Adam(const Parameters& like, const AdamOptions& options)
    : options_(options), m_(Parameters::ZerosLike(like)), v_(Parameters::ZerosLike(like)) {}

namespace {

template <typename Tensor>
void UpdateTensor(Tensor& p, Tensor& g, Tensor& m, Tensor& v, const AdamOptions& o, double l2,
                  float step_size, float eps_hat) {
  if (l2 > 0.0) g += static_cast<float>(l2) * p;
  if (o.grad_clip_norm > 0.0) {
    const double norm = std::sqrt(static_cast<double>(g.squaredNorm()));
    if (norm > o.grad_clip_norm) g *= static_cast<float>(o.grad_clip_norm / norm);
  }
  // 1 - beta in double: 1.0f - 0.999f is off by 5e-5 relative, which the
  // (double) bias correction would not cancel.
  const float b1 = static_cast<float>(o.beta1), b2 = static_cast<float>(o.beta2);
  const float c1 = static_cast<float>(1.0 - o.beta1), c2 = static_cast<float>(1.0 - o.beta2);
  m = b1 * m + c1 * g;
  v = b2 * v + c2 * g.cwiseProduct(g);
  p.array() -= step_size * m.array() / (v.array().sqrt() + eps_hat);
}

}  // namespace

void Adam::Step(Parameters* params, Parameters* grads) {
  ++step_count_;
  const double t = static_cast<double>(step_count_);
  const double c1 = 1.0 - std::pow(options_.beta1, t);
  const double c2 = 1.0 - std::pow(options_.beta2, t);
  // p -= lr * (m / c1) / (sqrt(v / c2) + eps), rearranged to avoid touching m and v.
  const float step_size = static_cast<float>(options_.learning_rate * std::sqrt(c2) / c1);
  const float eps_hat = static_cast<float>(options_.epsilon * std::sqrt(c2));
  for (size_t l = 0; l < params->weights.size(); ++l) {
    UpdateTensor(params->weights[l], grads->weights[l], m_.weights[l], v_.weights[l], options_,
                 options_.l2, step_size, eps_hat);
    UpdateTensor(params->biases[l], grads->biases[l], m_.biases[l], v_.biases[l], options_, 0.0,
                 step_size, eps_hat);
  }
}

}  // namespace aeropilot::nn
