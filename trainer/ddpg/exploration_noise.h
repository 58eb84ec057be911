// Exploration noise added to the actor's normalised action u in [-1, 1]^A,
// one process per episode, drawn once per decision:
//  - kOu: Ornstein-Uhlenbeck with MATLAB's semantics (the paper's; ou_noise.h);
//  - kGaussian: i.i.d. N(0, sigma) per decision and dimension (the usual
//    TD3 choice; noise.mean, theta and dt do not apply).
// Both follow one global sigma schedule (ScheduledSigma), set before each
// sample, so episodes started late explore as little as the run's age says.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "trainer/ddpg/ou_noise.h"

namespace aeropilot::ddpg {

enum class NoiseType { kOu, kGaussian };

// sigma_i = max(sigma0_i (1 - sigma_decay)^env_steps, sigma_min), with
// sigma0 = options.sigma (one value for all `dims`, or one per dimension).
std::vector<double> ScheduledSigma(const OuOptions& options, int dims, int64_t env_steps);

class ExplorationNoise {
 public:
  ExplorationNoise() = default;
  // Preconditions as OuNoise's.
  ExplorationNoise(NoiseType type, int dims, const OuOptions& options, uint64_t seed);

  // The sigma of the next sample.
  void set_sigma(std::vector<double> sigma);
  const std::vector<double>& Sample();

 private:
  NoiseType type_ = NoiseType::kOu;
  OuNoise ou_;
  std::vector<double> sigma_, x_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace aeropilot::ddpg
