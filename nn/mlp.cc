#include "nn/mlp.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace aeropilot::nn {

template <typename Scalar>
BasicParameters<Scalar> BasicParameters<Scalar>::ZerosLike(const BasicParameters& like) {
  BasicParameters out;
  for (const auto& w : like.weights) out.weights.push_back(Matrix::Zero(w.rows(), w.cols()));
  for (const auto& b : like.biases) out.biases.push_back(Vector::Zero(b.size()));
  return out;
}

template <typename Scalar>
void BasicParameters<Scalar>::SetZero() {
  for (auto& w : weights) w.setZero();
  for (auto& b : biases) b.setZero();
}

template <typename Scalar>
int64_t BasicParameters<Scalar>::Size() const {
  int64_t n = 0;
  for (const auto& w : weights) n += w.size();
  for (const auto& b : biases) n += b.size();
  return n;
}

template <typename Scalar>
BasicMlp<Scalar>::BasicMlp(std::vector<int> sizes, OutputActivation output)
    : sizes_(std::move(sizes)), output_(output) {
  bool valid = sizes_.size() >= 2;
  for (int s : sizes_) valid = valid && s > 0;
  if (!valid) {
    std::fprintf(stderr, "nn::Mlp: sizes need at least input and output, all > 0\n");
    std::abort();
  }
  for (int l = 0; l < num_layers(); ++l) {
    params_.weights.push_back(Matrix::Zero(sizes_[l + 1], sizes_[l]));
    params_.biases.push_back(Vector::Zero(sizes_[l + 1]));
  }
}

template <typename Scalar>
void BasicMlp<Scalar>::Initialise(std::mt19937_64& rng, double output_scale) {
  for (int l = 0; l < num_layers(); ++l) {
    const double limit = std::sqrt(6.0 / (sizes_[l] + sizes_[l + 1]));
    std::uniform_real_distribution<double> u(-limit, limit);
    auto& w = params_.weights[l];
    // Row-major draw order so the same seed gives the same net whatever the storage.
    for (int i = 0; i < w.rows(); ++i)
      for (int j = 0; j < w.cols(); ++j) w(i, j) = static_cast<Scalar>(u(rng));
    params_.biases[l].setZero();
  }
  params_.weights.back() *= static_cast<Scalar>(output_scale);
}

template <typename Scalar>
const typename BasicMlp<Scalar>::Matrix& BasicMlp<Scalar>::Forward(const Matrix& x,
                                                                   Workspace* ws) const {
  const int layers = num_layers();
  ws->activations.resize(layers + 1);
  ws->activations[0] = x;
  for (int l = 0; l < layers; ++l) {
    Matrix& z = ws->activations[l + 1];
    z.resize(sizes_[l + 1], x.cols());
    z.noalias() = params_.weights[l] * ws->activations[l];
    z.colwise() += params_.biases[l];
    if (l + 1 < layers) {
      z = z.cwiseMax(Scalar(0));
    } else if (output_ == OutputActivation::kTanh) {
      z = z.array().tanh().matrix();
    }
  }
  return ws->activations[layers];
}

template <typename Scalar>
void BasicMlp<Scalar>::Backward(Workspace* ws, const Matrix& dy, Parameters* grads,
                                Matrix* dx) const {
  const int layers = num_layers();
  Matrix& delta = ws->delta;
  const Matrix& y = ws->activations[layers];
  if (output_ == OutputActivation::kTanh) {
    delta = (dy.array() * (Scalar(1) - y.array().square())).matrix();
  } else {
    delta = dy;
  }
  for (int l = layers - 1; l >= 0; --l) {
    const Matrix& input = ws->activations[l];
    if (grads != nullptr) {
      grads->weights[l].noalias() += delta * input.transpose();
      grads->biases[l].noalias() += delta.rowwise().sum();
    }
    if (l == 0 && dx == nullptr) break;
    Matrix& prev = ws->delta_prev;
    prev.resize(sizes_[l], delta.cols());
    prev.noalias() = params_.weights[l].transpose() * delta;
    if (l > 0) {
      // ReLU derivative: the activation is positive exactly where it passed.
      prev = (input.array() > Scalar(0)).select(prev, Scalar(0));
      delta.swap(prev);
    } else {
      *dx = prev;
    }
  }
}

template <typename Scalar>
void BasicMlp<Scalar>::SoftUpdateFrom(const BasicMlp& source, Scalar tau) {
  for (int l = 0; l < num_layers(); ++l) {
    params_.weights[l] = tau * source.params_.weights[l] + (Scalar(1) - tau) * params_.weights[l];
    params_.biases[l] = tau * source.params_.biases[l] + (Scalar(1) - tau) * params_.biases[l];
  }
}

template <typename To, typename From>
BasicMlp<To> CastMlp(const BasicMlp<From>& from) {
  BasicMlp<To> to(from.sizes(), from.output_activation());
  for (int l = 0; l < from.num_layers(); ++l) {
    to.params().weights[l] = from.params().weights[l].template cast<To>();
    to.params().biases[l] = from.params().biases[l].template cast<To>();
  }
  return to;
}

template struct BasicParameters<float>;
template struct BasicParameters<double>;
template class BasicMlp<float>;
template class BasicMlp<double>;
template BasicMlp<double> CastMlp<double, float>(const BasicMlp<float>&);
template BasicMlp<float> CastMlp<float, double>(const BasicMlp<double>&);

}  // namespace aeropilot::nn
