#include "trainer/ddpg/replay_priorities.h"

#include <algorithm>
#include <cmath>

namespace aeropilot::ddpg {

double AnnealedBeta(double beta0, int64_t updates, int64_t planned_updates) {
  if (planned_updates < 1) return 1.0;
  const double f = std::min(1.0, static_cast<double>(updates) / static_cast<double>(planned_updates));
  return beta0 + (1.0 - beta0) * f;
}

ReplayPriorities::ReplayPriorities(int64_t capacity, const PriorityOptions& options)
    : options_(options), tree_(capacity), raw_(capacity, 0.0) {}

void ReplayPriorities::Added(int64_t slot) {
  raw_[slot] = max_priority_;
  tree_.Set(slot, std::pow(max_priority_, options_.alpha));
}

void ReplayPriorities::Sample(int n, int64_t size, double beta, std::mt19937_64& rng,
                              std::vector<int64_t>* slots, nn::MatrixF* weights) const {
  slots->resize(n);
  weights->resize(1, n);
  const double total = tree_.Total(), part = total / n;
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  double max_w = 0.0;
  std::vector<double> w(n);
  for (int j = 0; j < n; ++j) {
    const int64_t slot = std::min(tree_.Find((j + uniform(rng)) * part), size - 1);
    (*slots)[j] = slot;
    // (N P(i))^-beta; the largest weight is that of the least likely sample.
    w[j] = std::pow(static_cast<double>(size) * tree_.Get(slot) / total, -beta);
    max_w = std::max(max_w, w[j]);
  }
  for (int j = 0; j < n; ++j) (*weights)(0, j) = static_cast<float>(w[j] / max_w);
}

void ReplayPriorities::Update(const std::vector<int64_t>& slots, const nn::MatrixF& td_error) {
  for (size_t j = 0; j < slots.size(); ++j) {
    const double p = std::abs(static_cast<double>(td_error(0, static_cast<int64_t>(j)))) + options_.epsilon;
    if (!std::isfinite(p)) continue;  // a non-finite error keeps the old priority
    raw_[slots[j]] = p;
    tree_.Set(slots[j], std::pow(p, options_.alpha));
    max_priority_ = std::max(max_priority_, p);
  }
}

double ReplayPriorities::priority(int64_t slot) const { return raw_[slot]; }

void ReplayPriorities::Restore(const std::vector<double>& priorities, double max_priority) {
  tree_ = SumTree(static_cast<int64_t>(raw_.size()));
  std::fill(raw_.begin(), raw_.end(), 0.0);
  for (size_t k = 0; k < priorities.size(); ++k) {
    raw_[k] = priorities[k];
    tree_.Set(static_cast<int64_t>(k), std::pow(priorities[k], options_.alpha));
  }
  max_priority_ = max_priority;
}

}  // namespace aeropilot::ddpg
