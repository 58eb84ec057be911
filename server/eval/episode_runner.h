// One evaluation episode: a policy flying sim::Episode, so the reward, the
// reference filter, the initial state, the observation and how the episode
// ends (the config's divergence options) come from the same code path as
// training; with its metrics and, on request, the trajectory.
#pragma once

#include <atomic>
#include <vector>

#include "server/eval/gain_policy.h"
#include "server/eval/response_metrics.h"
#include "server/sim/episode.h"

namespace aeropilot::eval {

struct EpisodeMetricsResult {
  double episode_return = 0;
  bool stable = false;
  bool terminated = false;  // the sim ended the episode as diverged
  StepResponseMetrics step;
  double peak_abs_delta_rad = 0;
  double peak_abs_delta_dot_rad_s = 0;
};

struct EpisodeRun {
  EpisodeMetricsResult metrics;
  std::vector<sim::EpisodeSnapshot> states;  // t = 0 and after every step (if kept)
  std::vector<sim::Gains> gains;             // gains[k] held over step k (if kept)
  bool stopped = false;                      // cut short by the stop flag
};

// The stability verdict of an episode judges growth, not presence, of an
// oscillation, and is unstable in the two ways a margin trial is (margins.h):
// - diverged: the sim terminated it, or the fin reached kEpisodeFinLimitRad
//   (90 deg, the margin trials' bound: a loop past its critical gain swings
//   the fin to hundreds of degrees in a limit cycle that does not grow);
// - growing: the fin rate averaged over the policy's decision interval
//   (TrailingMean: a policy that changes its gains every N steps puts a
//   forced step into delta_dot at each change, a ripple at the decision rate
//   that is not instability) carries an oscillation over the second half by
//   AnalyseEnvelopeGrowth: half-cycles above kEpisodeOscillationFloor lasting
//   to the end (within kEpisodeQuietAtEndS), an ln-amplitude slope above
//   kEpisodeMinGrowthPerS, and a last-quarter envelope above the second
//   quarter's (the episode's own early envelope, which holds the tail of the
//   step transient).
// docs/eval.md says how these were calibrated.
inline constexpr double kEpisodeFinLimitRad = 1.5707963267948966;
inline constexpr double kEpisodeOscillationFloor = 1e-2;  // rad/s
inline constexpr double kEpisodeQuietAtEndS = 0.3;
inline constexpr double kEpisodeMinGrowthPerS = 0.05;
inline constexpr int kEpisodeMinHalfCycles = 6;

// How often a running episode looks at its stop flag: every control step
// (a relaxed atomic load beside at least one RK4 substep), so a call that is
// cancelled, past its deadline or cut by the server's shutdown stops within
// one step of its supervisor raising the flag, however long the episode.
inline constexpr int kStopCheckEverySteps = 1;

// The policy is asked at steps 0, N, 2N, ... (N = decision_interval >= 1)
// with the episode's observation; its gains are held in between. If `stop`
// (may be null) turns true the episode ends where it is and the run is
// incomplete: `stopped` is set and nothing else in it is meaningful.
EpisodeRun RunEpisode(const GainPolicy& policy, const sim::EpisodeConfig& config,
                      int decision_interval, bool keep_trajectory,
                      const std::atomic<bool>* stop = nullptr);

}  // namespace aeropilot::eval
