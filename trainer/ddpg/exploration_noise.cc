#include "trainer/ddpg/exploration_noise.h"

#include <algorithm>
#include <cmath>

namespace aeropilot::ddpg {

std::vector<double> ScheduledSigma(const OuOptions& options, int dims, int64_t env_steps) {
  std::vector<double> s(dims);
  const double f = std::pow(1.0 - options.sigma_decay, static_cast<double>(env_steps));
  for (int i = 0; i < dims; ++i) {
    const double s0 = options.sigma.size() == 1 ? options.sigma[0] : options.sigma[i];
    s[i] = std::max(s0 * f, options.sigma_min);
  }
  return s;
}

ExplorationNoise::ExplorationNoise(NoiseType type, int dims, const OuOptions& options, uint64_t seed)
    : type_(type), x_(dims, 0.0) {
  if (type_ == NoiseType::kOu) {
    ou_ = OuNoise(dims, options, seed);
  } else {
    rng_.seed(seed);
    sigma_ = ScheduledSigma(options, dims, 0);
  }
}

void ExplorationNoise::set_sigma(std::vector<double> sigma) {
  if (type_ == NoiseType::kOu) ou_.set_sigma(std::move(sigma));
  else sigma_ = std::move(sigma);
}

const std::vector<double>& ExplorationNoise::Sample() {
  if (type_ == NoiseType::kOu) return ou_.Sample();
  for (size_t i = 0; i < x_.size(); ++i) x_[i] = sigma_[i] * normal_(rng_);
  return x_;
}

}  // namespace aeropilot::ddpg
