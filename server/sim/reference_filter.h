// Shaped reference model (paper Eq. 23):
//   a_ref(s) / a_zc(s) = (-0.0363 s + 1) / (0.009 s^2 + 0.33 s + 1),
// discretised exactly with a zero-order hold at the control step. Used in the
// reward only.
#pragma once

#include <array>

namespace aeropilot::sim {

struct ReferenceModel {
  double num1 = -0.0363, num0 = 1.0;            // numerator b1 s + b0
  double den2 = 0.009, den1 = 0.33, den0 = 1.0;  // denominator a2 s^2 + a1 s + a0
};

class ReferenceFilter {
 public:
  // Discretises `model` at dt (matrix exponential of the augmented system).
  explicit ReferenceFilter(double dt, const ReferenceModel& model = {});

  // Zero state, zero output.
  void Reset() { x_ = {0.0, 0.0}; }

  // Holds u over one step; returns the output at the end of the step.
  double Step(double u);

  double output() const { return c_[0] * x_[0] + c_[1] * x_[1]; }

 private:
  std::array<double, 4> ad_{};  // row-major 2x2
  std::array<double, 2> bd_{};
  std::array<double, 2> c_{};
  std::array<double, 2> x_{};
};

}  // namespace aeropilot::sim
