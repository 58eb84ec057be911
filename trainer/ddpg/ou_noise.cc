#include "trainer/ddpg/ou_noise.h"

#include <algorithm>
#include <cmath>

namespace aeropilot::ddpg {

OuNoise::OuNoise(int dims, const OuOptions& options, uint64_t seed)
    : options_(options), x_(dims, options.mean), rng_(seed) {
  if (options.sigma.size() == 1) sigma_.assign(dims, options.sigma[0]);
  else sigma_ = options.sigma;
}

const std::vector<double>& OuNoise::Sample() {
  const double sqrt_dt = std::sqrt(options_.dt);
  for (size_t i = 0; i < x_.size(); ++i) {
    x_[i] += options_.theta * (options_.mean - x_[i]) * options_.dt +
             sigma_[i] * sqrt_dt * normal_(rng_);
    sigma_[i] = std::max(sigma_[i] * (1.0 - options_.sigma_decay), options_.sigma_min);
  }
  return x_;
}

}  // namespace aeropilot::ddpg
