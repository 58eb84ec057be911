// One episode in flight, seen from the learner: turns the env server's step
// results into replay transitions and, at the end, a finished-episode
// record. A transition starts at a decision and spans n_step decisions (each
// held for action_repeat control steps), or fewer where the episode ends
// first; its reward is the discounted sum of the rewards of the control steps
// it spans, and it bootstraps from its last observation with gamma to the
// number of those steps, unless the episode diverged there (terminal) or hit
// its time limit without bootstrap_on_truncation. Pure: no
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
  int n_step = 1;       // decisions a transition spans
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
  float reward = 0.0f;    // discounted sum over the control steps it spans
  float discount = 0.0f;  // gamma to the number of those steps: the bootstrap's factor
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
  // Oldest first: none while a window fills, one per completed decision
  // after that, the whole window (up to n_step) when the episode ends.
  std::vector<Transition> transitions;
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
  // The transition from the window's k-th oldest decision to the current observation.
  Transition FromWindow(int k, bool done) const;

  // A completed decision whose transition waits for the decisions after it.
  struct HeldDecision {
    std::vector<float> observation, critic_observation, u;
    double reward = 0.0;  // discounted over its own control steps
    int steps = 0;
  };

  const TrackerOptions* options_ = nullptr;
  EpisodeStart start_;
  std::vector<float> obs_n_, critic_, u_;
  std::vector<float> decision_obs_, decision_critic_;
  double decision_reward_ = 0.0, decision_discount_ = 1.0;
  int since_decision_ = 0;
  std::vector<HeldDecision> window_;  // a ring of n_step entries
  int window_oldest_ = 0, window_size_ = 0;
  std::vector<double> action_sum_;
  double ret_ = 0.0;
  int steps_ = 0;
};

}  // namespace aeropilot::trainer
