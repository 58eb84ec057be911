#include "trainer/ddpg/ou_noise.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace aeropilot::ddpg {

OuNoise::OuNoise(int dims, const OuOptions& options, uint64_t seed)
    : options_(options), x_(dims, options.mean), rng_(seed) {
  if (dims <= 0) throw std::invalid_argument("noise: dimension must be > 0");
  if (!(options.theta >= 0.0) || !std::isfinite(options.theta))
    throw std::invalid_argument("noise.theta: must be finite and >= 0");
  if (!(options.dt > 0.0)) throw std::invalid_argument("noise.dt: must be > 0");
  if (!(options.sigma_decay >= 0.0 && options.sigma_decay < 1.0))
    throw std::invalid_argument("noise.sigma_decay: must be in [0, 1)");
  if (options.sigma.size() == 1) {
    sigma_.assign(dims, options.sigma[0]);
  } else if (static_cast<int>(options.sigma.size()) == dims) {
    sigma_ = options.sigma;
  } else {
    throw std::invalid_argument("noise.sigma: need 1 or " + std::to_string(dims) + " values, got " +
                                std::to_string(options.sigma.size()));
  }
  for (double s : sigma_)
    if (!(s >= 0.0) || !std::isfinite(s)) throw std::invalid_argument("noise.sigma: must be >= 0");
}

void OuNoise::Reset() { std::fill(x_.begin(), x_.end(), options_.mean); }

const std::vector<double>& OuNoise::Sample() {
  const double sqrt_dt = std::sqrt(options_.dt);
  for (size_t i = 0; i < x_.size(); ++i) {
    x_[i] += options_.theta * (options_.mean - x_[i]) * options_.dt +
             sigma_[i] * sqrt_dt * normal_(rng_);
    sigma_[i] = std::max(sigma_[i] * (1.0 - options_.sigma_decay), options_.sigma_min);
  }
  return x_;
}

std::string OuNoise::RngState() const {
  std::ostringstream s;
  s << rng_;
  return s.str();
}

void OuNoise::SetRngState(const std::string& text) {
  std::istringstream s(text);
  s >> rng_;
  normal_.reset();
  if (!s) throw std::runtime_error("noise: bad generator state in checkpoint");
}

}  // namespace aeropilot::ddpg
