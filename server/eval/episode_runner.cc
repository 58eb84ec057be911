#include "server/eval/episode_runner.h"

#include <algorithm>
#include <array>
#include <span>
#include <cmath>

#include "server/eval/oscillation.h"

namespace aeropilot::eval {

EpisodeRun RunEpisode(const GainPolicy& policy, const sim::EpisodeConfig& config,
                      int decision_interval, bool keep_trajectory,
                      const std::atomic<bool>* stop) {
  sim::Episode ep;
  ep.Reset(config);
  EpisodeRun run;
  const size_t n = static_cast<size_t>(config.max_steps) + 1;
  std::vector<double> t, az, dd;
  t.reserve(n);
  az.reserve(n);
  dd.reserve(n);
  if (keep_trajectory) {
    run.states.reserve(n);
    run.gains.reserve(n - 1);
  }
  auto record = [&] {
    const sim::EpisodeSnapshot s = ep.Snapshot();
    t.push_back(s.t);
    az.push_back(s.az);
    dd.push_back(s.delta_dot);
    run.metrics.peak_abs_delta_rad = std::max(run.metrics.peak_abs_delta_rad, std::abs(s.delta));
    run.metrics.peak_abs_delta_dot_rad_s =
        std::max(run.metrics.peak_abs_delta_dot_rad_s, std::abs(s.delta_dot));
    if (keep_trajectory) run.states.push_back(s);
  };
  record();
  std::array<double, sim::kMaxObservationSize> obs{};
  sim::Gains g;
  double ret = 0.0;
  while (!ep.done()) {
    if (stop && ep.step() % kStopCheckEverySteps == 0 && stop->load(std::memory_order_relaxed)) {
      run.stopped = true;
      return run;
    }
    if (ep.step() % decision_interval == 0) {
      const int size = ep.Observe(obs);
      g = policy.GainsFor(std::span<const double>(obs.data(), size));
    }
    const auto a = g.ToArray();
    const sim::StepOutcome out = ep.Step(a);
    ret += out.reward;
    if (keep_trajectory) run.gains.push_back(g);
    if (out.terminated) {
      run.metrics.terminated = true;
      break;
    }
    record();
  }
  run.metrics.episode_return = ret;
  run.metrics.step = ComputeStepMetrics(t, az, config.command_mps2);
  if (run.metrics.terminated || run.metrics.peak_abs_delta_rad >= kEpisodeFinLimitRad) {
    run.metrics.stable = false;
  } else {
    const double end = t.back();
    OscillationOptions o;
    o.from_t = 0.5 * end;
    o.amplitude_floor = kEpisodeOscillationFloor;
    o.min_half_cycles = kEpisodeMinHalfCycles;
    o.max_quiet_at_end_s = kEpisodeQuietAtEndS;
    const std::vector<double> rate = TrailingMean(dd, decision_interval);
    run.metrics.stable =
        !AnalyseEnvelopeGrowth(t, rate, o, 0.25 * end, 0.75 * end, kEpisodeMinGrowthPerS).growing;
  }
  return run;
}

}  // namespace aeropilot::eval
