// A fully connected network (multi-layer perceptron) with ReLU hidden layers
// and a linear or tanh output, on column batches, with the backward pass
// written out. Scalar is float for training and inference; double exists for
// the finite-difference gradient checks.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

namespace aeropilot::nn {

enum class OutputActivation { kLinear, kTanh };

// The learnable tensors of a network, layer by layer: weights[l] is
// (sizes[l+1] x sizes[l]), biases[l] has sizes[l+1] entries. Also used for
// gradients and optimiser moments, which have the same shapes.
template <typename Scalar>
struct BasicParameters {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  std::vector<Matrix> weights;
  std::vector<Vector> biases;

  // Same shapes as `like`, all zeros.
  static BasicParameters ZerosLike(const BasicParameters& like);
  void SetZero();
  // Number of scalars in all tensors.
  int64_t Size() const;
};

template <typename Scalar>
class BasicMlp {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Parameters = BasicParameters<Scalar>;

  // Activations kept by Forward for Backward; reuse one per caller (and per
  // thread) so that repeated calls do not allocate.
  struct Workspace {
    std::vector<Matrix> activations;  // [0] = input, [l+1] = output of layer l
    Matrix delta, delta_prev;
  };

  BasicMlp() = default;
  // sizes = (input, hidden..., output), at least two entries, all > 0: a
  // precondition (callers validate what they read; a violation aborts).
  // Parameters are zero until Initialise.
  BasicMlp(std::vector<int> sizes, OutputActivation output);

  // Glorot-uniform weights (MATLAB's default for fully connected layers),
  // zero biases; the output layer's weights are then multiplied by
  // `output_scale` (1 keeps Glorot; small values start near the output bias).
  void Initialise(std::mt19937_64& rng, double output_scale = 1.0);

  // x: (input_size x batch). Returns (output_size x batch), a reference into
  // `ws` valid until the next call with the same workspace.
  const Matrix& Forward(const Matrix& x, Workspace* ws) const;

  // Backpropagates dL/dy (output_size x batch) through the activations left
  // in `ws` by the last Forward. Adds the parameter gradients to `grads` (if
  // not null) and writes dL/dx (input_size x batch) to `dx` (if not null).
  void Backward(Workspace* ws, const Matrix& dy, Parameters* grads, Matrix* dx) const;

  const std::vector<int>& sizes() const { return sizes_; }
  int input_size() const { return sizes_.front(); }
  int output_size() const { return sizes_.back(); }
  int num_layers() const { return static_cast<int>(sizes_.size()) - 1; }
  OutputActivation output_activation() const { return output_; }

  Parameters& params() { return params_; }
  const Parameters& params() const { return params_; }

  // target <- tau * source + (1 - tau) * target (soft target update).
  void SoftUpdateFrom(const BasicMlp& source, Scalar tau);

 private:
  std::vector<int> sizes_;
  OutputActivation output_ = OutputActivation::kLinear;
  Parameters params_;
};

using Parameters = BasicParameters<float>;
using Mlp = BasicMlp<float>;
using MatrixF = Mlp::Matrix;
using VectorF = Mlp::Vector;

// Converts a network between scalar types (used by the gradient checks).
template <typename To, typename From>
BasicMlp<To> CastMlp(const BasicMlp<From>& from);

}  // namespace aeropilot::nn
