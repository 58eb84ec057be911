#include "trainer/episode_tracker.h"

#include <algorithm>
#include <cmath>

namespace aeropilot::trainer {

void EpisodeTracker::Start(const EpisodeStart& start, std::span<const double> observation,
                           std::span<const float> full_state_features) {
  start_ = start;
  ret_ = 0.0;
  steps_ = 0;
  since_decision_ = 0;
  action_sum_.assign(options_->action_size, 0.0);
  obs_n_.resize(options_->normaliser.size());
  critic_.resize(options_->critic_observation_size);
  u_.resize(options_->action_size);
  Observe(observation, full_state_features);
}

void EpisodeTracker::Observe(std::span<const double> observation, std::span<const float> features) {
  for (int i = 0; i < options_->normaliser.size(); ++i) {
    const double v = options_->normaliser.Apply(i, observation[i]);
    // A diverged episode's last observation is never bootstrapped from; keep it finite.
    obs_n_[i] = std::isfinite(v) ? static_cast<float>(std::fmax(-1e6, std::fmin(1e6, v))) : 0.0f;
  }
  if (options_->full_state_critic) critic_.assign(features.begin(), features.end());
  else critic_ = obs_n_;
}

void EpisodeTracker::Decide(std::span<const float> u) {
  decision_obs_ = obs_n_;
  decision_critic_ = critic_;
  decision_reward_ = 0.0;
  decision_discount_ = 1.0;
  u_.assign(u.begin(), u.end());
}

void EpisodeTracker::Sent(std::span<const double> action) {
  for (size_t i = 0; i < action.size(); ++i) action_sum_[i] += action[i];
}

StepOutcome EpisodeTracker::Step(const StepView& step) {
  Observe(step.observation, step.full_state_features);
  ++steps_;
  ret_ += step.reward;
  decision_reward_ += decision_discount_ * step.reward;
  decision_discount_ *= options_->gamma;
  const bool diverged = step.terminated;
  const bool truncated = !diverged && step.truncated;
  StepOutcome out;
  if (++since_decision_ >= options_->action_repeat || diverged || truncated) {
    out.transition = Transition{decision_obs_, decision_critic_, u_,
                                static_cast<float>(decision_reward_), obs_n_, critic_,
                                diverged || (truncated && !options_->bootstrap_on_truncation)};
    since_decision_ = 0;
  }
  if (diverged || truncated) {
    FinishedEpisode f{start_, ret_, steps_, diverged, {}};
    for (double a : action_sum_) f.mean_action.push_back(a / std::max(1, steps_));
    out.finished = std::move(f);
  }
  return out;
}

}  // namespace aeropilot::trainer
