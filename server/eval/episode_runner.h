// One evaluation episode: a policy flying sim::Episode (so the reward, the
// reference filter and the initial state come from the same code path as
// training), with its metrics and, on request, the trajectory.
#pragma once

#include <vector>

#include "server/eval/gain_policy.h"
#include "server/eval/response_metrics.h"
#include "server/sim/episode.h"

namespace aeropilot::eval {

struct EpisodeMetricsResult {
  double episode_return = 0;
  bool stable = false;
  bool terminated = false;
  StepResponseMetrics step;
  double peak_abs_delta_rad = 0;
  double peak_abs_delta_dot_rad_s = 0;
};

struct EpisodeRun {
  EpisodeMetricsResult metrics;
  std::vector<sim::EpisodeSnapshot> states;  // t = 0 and after every step (if kept)
  std::vector<sim::Gains> gains;             // gains[k] held over step k (if kept)
};

// The stability verdict of an episode: the state stayed finite, |alpha|
// stayed below 90 deg, and delta_dot carries no growing oscillation over the
// second half of the episode (the test of margins.h: amplitudes below
// 1e-2 rad/s ignored, the oscillation must last to the end).
inline constexpr double kStableAlphaLimitRad = 1.5707963267948966;
inline constexpr double kEpisodeOscillationFloor = 1e-2;
inline constexpr double kEpisodeQuietAtEndS = 0.3;

EpisodeRun RunEpisode(const GainPolicy& policy, const sim::EpisodeConfig& config,
                      bool keep_trajectory);

}  // namespace aeropilot::eval
