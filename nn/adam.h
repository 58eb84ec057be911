// Adam (Kingma & Ba) with MATLAB's training-option semantics: L2
// regularisation adds l2 * w to the gradient of every weight matrix (biases
// are not regularised, MATLAB's BiasL2Factor = 0), then each parameter tensor's
// gradient is clipped to an L2 norm of at most grad_clip_norm (MATLAB's
// GradientThresholdMethod "l2norm", applied per learnable), then the Adam
// update with bias correction.
#pragma once

#include <cstdint>

#include "nn/mlp.h"

namespace aeropilot::nn {

struct AdamOptions {
  double learning_rate = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double epsilon = 1e-8;
  double l2 = 0.0;              // weight-matrix L2 factor (0: off)
  double grad_clip_norm = 0.0;  // per-tensor L2-norm threshold (<= 0: off)
};

class Adam {
 public:
  Adam() = default;
  // Moments shaped like `like`, zero.
  Adam(const Parameters& like, const AdamOptions& options);

  // Updates `params` in place from `grads`. `grads` is modified (L2 term and
  // clipping are applied to it).
  void Step(Parameters* params, Parameters* grads);

  const AdamOptions& options() const { return options_; }
  void set_learning_rate(double lr) { options_.learning_rate = lr; }
  int64_t step_count() const { return step_count_; }

  // Moments and step counter, exposed for checkpointing.
  Parameters& first_moment() { return m_; }
  Parameters& second_moment() { return v_; }
  const Parameters& first_moment() const { return m_; }
  const Parameters& second_moment() const { return v_; }
  void set_step_count(int64_t n) { step_count_ = n; }

 private:
  AdamOptions options_;
  Parameters m_, v_;
  int64_t step_count_ = 0;
};

}  // namespace aeropilot::nn
