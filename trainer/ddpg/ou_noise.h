// Ornstein-Uhlenbeck exploration noise with MATLAB's semantics
// (rlOrnsteinUhlenbeckActionNoise): each Sample() advances
//   x <- x + theta (mu - x) Ts + sigma sqrt(Ts) N(0, 1)
// per dimension, returns the new x, then decays sigma <- max(sigma (1 - decay),
// sigma_min). Its stationary variance is sigma^2 / (2 theta - theta^2 Ts),
// sigma^2 / (2 theta) in the continuous limit.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace aeropilot::ddpg {

struct OuOptions {
  double mean = 0.0;
  double theta = 0.15;                // mean attraction [1/s]
  std::vector<double> sigma = {0.1};  // one value for all dimensions, or one per dimension
  double dt = 0.01;                   // Ts [s]
  double sigma_decay = 1e-6;          // per sample
  double sigma_min = 0.0;
};

class OuNoise {
 public:
  OuNoise() = default;
  // Preconditions (ParseConfig and ResolveRunSetup check them): dims > 0,
  // theta finite and >= 0, dt > 0, sigma_decay in [0, 1), sigma 1 or dims
  // values, each finite and >= 0.
  OuNoise(int dims, const OuOptions& options, uint64_t seed);

  const std::vector<double>& Sample();

  const std::vector<double>& state() const { return x_; }
  const std::vector<double>& sigma() const { return sigma_; }
  // Used to keep several per-episode processes on one global decay schedule.
  void set_sigma(std::vector<double> sigma) { sigma_ = std::move(sigma); }

 private:
  OuOptions options_;
  std::vector<double> x_, sigma_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace aeropilot::ddpg
