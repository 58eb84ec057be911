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
  window_.resize(options_->n_step);
  window_oldest_ = window_size_ = 0;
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

Transition EpisodeTracker::FromWindow(int k, bool done) const {
  // The discounts are powers of gamma (not running products), so one
  // decision's bootstrap factor is exactly gamma^action_repeat.
  double reward = 0.0;
  int steps = 0;
  for (int j = k; j < window_size_; ++j) {
    const HeldDecision& d = window_[(window_oldest_ + j) % options_->n_step];
    reward += std::pow(options_->gamma, steps) * d.reward;
    steps += d.steps;
  }
  const HeldDecision& first = window_[(window_oldest_ + k) % options_->n_step];
  return Transition{first.observation, first.critic_observation, first.u,
                    static_cast<float>(reward), static_cast<float>(std::pow(options_->gamma, steps)),
                    obs_n_, critic_, done};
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
  const bool ended = diverged || truncated;
  StepOutcome out;
  if (++since_decision_ >= options_->action_repeat || ended) {
    HeldDecision& held = window_[(window_oldest_ + window_size_) % options_->n_step];
    held.observation = decision_obs_;
    held.critic_observation = decision_critic_;
    held.u = u_;
    held.reward = decision_reward_;
    held.steps = since_decision_;
    ++window_size_;
    since_decision_ = 0;
    if (ended) {
      // Every decision still held ends here: a shorter window.
      const bool done = diverged || !options_->bootstrap_on_truncation;
      for (int k = 0; k < window_size_; ++k) out.transitions.push_back(FromWindow(k, done));
      window_size_ = 0;
    } else if (window_size_ == options_->n_step) {
      out.transitions.push_back(FromWindow(0, false));
      window_oldest_ = (window_oldest_ + 1) % options_->n_step;
      --window_size_;
    }
  }
  if (diverged || truncated) {
    FinishedEpisode f{start_, ret_, steps_, diverged, {}};
    for (double a : action_sum_) f.mean_action.push_back(a / std::max(1, steps_));
    out.finished = std::move(f);
  }
  return out;
}

}  // namespace aeropilot::trainer
