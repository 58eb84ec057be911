// Tracking reward (paper Eq. 24, Table "Hyper-parameters in shaping"):
//   r = -k_a ((a_z - a_target) / a_z_max)^2 - k_delta (delta_dot / delta_dot_max)^2
#pragma once

namespace aeropilot::sim {

struct RewardWeights {
  double k_a = 1.0;
  double k_delta = 0.1;
  double az_max = 100.0;        // m/s^2
  double delta_dot_max = 1.5;   // rad/s
};

inline double TrackingReward(const RewardWeights& w, double az, double az_target,
                             double delta_dot) {
  const double e = (az - az_target) / w.az_max;
  const double r = delta_dot / w.delta_dot_max;
  return -w.k_a * e * e - w.k_delta * r * r;
}

}  // namespace aeropilot::sim
