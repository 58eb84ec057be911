// Proportional prioritised experience replay (Schaul et al. 2016): slot i of
// the replay ring is drawn with probability P(i) = p_i / sum_k p_k, where
// p_i = (|delta_i| + epsilon)^alpha from its last TD error delta_i; a new
// transition gets the largest priority seen so far (so it is drawn at least
// once soon). The bias is corrected by the importance-sampling weights
// w_i = (N P(i))^-beta divided by the batch's largest, N the transitions held;
// beta grows linearly from beta0 to 1 over the run's updates (AnnealedBeta).
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "nn/mlp.h"
#include "trainer/ddpg/sum_tree.h"

namespace aeropilot::ddpg {

struct PriorityOptions {
  bool enabled = false;   // agent.prioritised_replay
  double alpha = 0.6;     // agent.priority_alpha: 0 is uniform
  double beta0 = 0.4;     // agent.priority_beta0: the weights' exponent at the first update
  double epsilon = 1e-6;  // agent.priority_epsilon: keeps a zero-error transition drawable
};

// beta0 + (1 - beta0) * updates / planned_updates, at most 1 (planned_updates < 1: 1).
double AnnealedBeta(double beta0, int64_t updates, int64_t planned_updates);

class ReplayPriorities {
 public:
  ReplayPriorities() = default;
  // Preconditions (ParseConfig): capacity > 0, alpha >= 0, epsilon > 0.
  ReplayPriorities(int64_t capacity, const PriorityOptions& options);

  // Slot `slot` holds a new transition: the largest priority so far.
  void Added(int64_t slot);
  // Draws n slots among the first `size` (stratified: one uniform mass in each
  // of n equal parts of the total, as the paper) into `slots`, and their
  // normalised importance-sampling weights (1 x n) into `weights`.
  // Precondition: 0 < size <= capacity, every slot below size added.
  void Sample(int n, int64_t size, double beta, std::mt19937_64& rng, std::vector<int64_t>* slots,
              nn::MatrixF* weights) const;
  // New priorities from the TD errors (1 x n) of the drawn slots.
  void Update(const std::vector<int64_t>& slots, const nn::MatrixF& td_error);

  // The raw priority (|delta| + epsilon) behind a slot's tree value, and the largest one.
  double priority(int64_t slot) const;
  double max_priority() const { return max_priority_; }
  // The probability of drawing `slot` (its tree value over the total).
  double probability(int64_t slot) const { return tree_.Get(slot) / tree_.Total(); }

  // For checkpoints: the raw priorities of slots in a given order, and back.
  // Restore sets slot k to priorities[k] for k < priorities.size() and the largest to max_priority.
  void Restore(const std::vector<double>& priorities, double max_priority);

 private:
  PriorityOptions options_;
  SumTree tree_;             // p_i^alpha
  std::vector<double> raw_;  // p_i = |delta_i| + epsilon (what a checkpoint keeps)
  double max_priority_ = 1.0;
};

}  // namespace aeropilot::ddpg
