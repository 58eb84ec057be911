// One episode in flight, seen from the learner: turns the env server's step
// results into replay transitions (one per decision, spanning the
// action_repeat control steps the decision is held, with the discounted sum
// of their rewards) and, at the end, a finished-episode record. Pure: no
// gRPC, no clock; the server's reward, terminated and truncated are taken
// as they are (the episode's outcome is the sim's, set by the episode
// options).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "nn/observation_normaliser.h"

namespace aeropilot::trainer {

struct TrackerOptions {
  nn::ObservationNormaliser normaliser;
  bool full_state_critic = false;  // the critic sees full-state features, else the normalised observation
  int action_size = 0;
  int critic_observation_size = 0;
  int action_repeat = 1;
  double gamma = 0.99;  // per control step
  bool bootstrap_on_truncation = true;
};

// Where an episode started (for the per-episode log).
struct EpisodeStart {
  int64_t index = 0;  // run-wide start order
  uint64_t seed = 0;
  double alpha0_deg = 0, mach0 = 0, h0_m = 0;
};

// What one control step looked like at its end.
struct StepView {
  std::span<const double> observation;        // raw, as the server sent it
  std::span<const float> full_state_features;  // used with full_state_critic
  double reward = 0.0;
  bool terminated = false;  // diverged (the sim's rule)
  bool truncated = false;
};

// A replay transition; the spans point into the tracker, valid until its next call.
struct Transition {
  std::span<const float> observation, critic_observation, action;
  float reward = 0.0f;  // discounted sum over the decision's control steps
  std::span<const float> next_observation, next_critic_observation;
  bool done = false;  // no bootstrap from the next observation
};

struct FinishedEpisode {
  EpisodeStart start;
  double ret = 0.0;
  int steps = 0;
  bool diverged = false;
  std::vector<double> mean_action;  // physical, per dimension
};

struct StepOutcome {
  std::optional<Transition> transition;
  std::optional<FinishedEpisode> finished;
};

class EpisodeTracker {
 public:
  EpisodeTracker() = default;
  explicit EpisodeTracker(const TrackerOptions* options) : options_(options) {}

  // A new episode at its reset observation.
  void Start(const EpisodeStart& start, std::span<const double> observation,
             std::span<const float> full_state_features);
  // Whether the actor is asked this step (else the last decision is held).
  bool deciding() const { return since_decision_ == 0; }
  // The decision: u in [-1, 1]^A (with exploration), held for action_repeat steps.
  void Decide(std::span<const float> u);
  // The physical action sent this step (for the episode's mean action).
  void Sent(std::span<const double> action);
  StepOutcome Step(const StepView& step);

  const std::vector<float>& observation() const { return obs_n_; }  // normalised
  const std::vector<float>& u() const { return u_; }

 private:
  void Observe(std::span<const double> observation, std::span<const float> features);

  const TrackerOptions* options_ = nullptr;
  EpisodeStart start_;
  std::vector<float> obs_n_, critic_, u_;
  std::vector<float> decision_obs_, decision_critic_;
  double decision_reward_ = 0.0, decision_discount_ = 1.0;
  int since_decision_ = 0;
  std::vector<double> action_sum_;
  double ret_ = 0.0;
  int steps_ = 0;
};

}  // namespace aeropilot::trainer
