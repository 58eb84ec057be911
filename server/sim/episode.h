// One airframe episode (EnvPool style: a plain object with Reset/Step over
// fixed-size storage; no allocation after construction).
#pragma once

#include <cstdint>
#include <span>

#include "server/sim/action_space.h"
#include "server/sim/airframe.h"
#include "server/sim/closed_loop.h"
#include "server/sim/episode_config.h"
#include "server/sim/plant_state.h"
#include "server/sim/reference_filter.h"
#include "server/sim/reward.h"

namespace aeropilot::sim {

// What a user sees of an episode (SPEC's full state plus bookkeeping).
struct EpisodeSnapshot {
  double t, alpha, q, theta, mach, h, delta, delta_dot, az, az_ref, x_i, az_cmd;
  int step;
};

struct StepOutcome {
  double reward = 0.0;
  bool terminated = false;  // diverged: non-finite state or |alpha| past the limit
  bool truncated = false;   // max_steps reached
};

class Episode {
 public:
  Episode();

  // Starts an episode at config's initial state (LevelFlightState: q0 = 0,
  // theta0 = alpha0, actuator at rest, xI = 0), reference filter at zero.
  void Reset(const EpisodeConfig& config);

  // Advances one control step with `action` held constant (length and
  // finiteness checked by the caller with ValidateAction; entries are clipped
  // to the action space here). Requires !done(). The reward (Eq. 24) is
  // evaluated at the end of the step and floored at config.reward_floor. The
  // episode terminates as diverged when the state (a_z included) or the
  // reward stops being finite (reward: config.diverged_step_reward for this
  // step plus as much per remaining step) or when |alpha| exceeds
  // config.alpha_limit_rad (the step's floored reward plus
  // diverged_step_reward per remaining step); otherwise it is truncated once
  // max_steps steps are flown. This is the one rule of how an episode ends:
  // servers, evaluators and trainers read terminated and reward from here.
  // With the defaults (no limit, no floor, -10) it is SPEC's rule.
  StepOutcome Step(std::span<const double> action);

  // The observation of the current state (sim::Observe of the episode's
  // action mode); `out` holds kMaxObservationSize. Returns the number of
  // entries written.
  int Observe(std::span<double> out) const;

  EpisodeSnapshot Snapshot() const;

  bool done() const { return done_; }
  int step() const { return step_; }
  const EpisodeConfig& config() const { return config_; }
  const PlantState& state() const { return x_; }

 private:
  double AzTarget() const;

  EpisodeConfig config_;
  AirframeModel model_;
  ReferenceFilter reference_;
  RewardWeights weights_;
  PlantState x_{};
  double az_ = 0.0;
  int step_ = 0;
  bool done_ = false;
};

}  // namespace aeropilot::sim
