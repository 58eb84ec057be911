// Experience replay: a ring of transitions stored column-wise in float32 (one
// column per transition) so a mini-batch is a column gather. Uniform, or
// prioritised once EnablePriorities is called (trainer/ddpg/replay_priorities.h).
// Observations are stored already normalised; `critic_obs` is what the critic
// sees (the actor's observation, or features of the full simulator state).
#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <vector>

#include "nn/mlp.h"
#include "nn/tensor_archive.h"
#include "trainer/ddpg/replay_priorities.h"

namespace aeropilot::ddpg {

using nn::MatrixF;

struct Batch {
  MatrixF obs, critic_obs, action, reward, discount, next_obs, next_critic_obs, done;  // columns = samples
  MatrixF weight;              // prioritised: importance-sampling weights (1 x n); uniform: empty
  std::vector<int64_t> slot;   // prioritised: the ring slots drawn
};

class ReplayBuffer {
 public:
  ReplayBuffer() = default;
  // Precondition: capacity > 0 (agent.replay_capacity is checked by ParseConfig).
  ReplayBuffer(int64_t capacity, int obs_size, int critic_obs_size, int action_size);

  // Copies one transition in, overwriting the oldest when full. `discount`
  // multiplies the bootstrap from the next observation (gamma to the number
  // of control steps the transition spans); `done` is 1 for a terminal
  // transition (no bootstrap), else 0.
  void Add(const float* obs, const float* critic_obs, const float* action, float reward, float discount,
           const float* next_obs, const float* next_critic_obs, bool done);

  // Draws `n` indices uniformly with replacement into `batch` (resized; no
  // weights). Precondition: size() > 0.
  void Sample(int n, std::mt19937_64& rng, Batch* batch) const;

  // Prioritised replay from now on. Precondition: size() == 0, options checked
  // by ParseConfig.
  void EnablePriorities(const PriorityOptions& options);
  bool prioritised() const { return priorities_.has_value(); }
  const ReplayPriorities& priorities() const { return *priorities_; }
  // Draws `n` transitions by priority into `batch`, with their weights at
  // `beta` and their slots. Preconditions: prioritised(), size() > 0.
  void SamplePrioritised(int n, double beta, std::mt19937_64& rng, Batch* batch) const;
  // The drawn transitions' new priorities from their TD errors (1 x n).
  void UpdatePriorities(const Batch& batch, const MatrixF& td_error);

  int64_t size() const { return size_; }
  int64_t capacity() const { return capacity_; }

  // Stored transitions oldest first, as replay/* tensors (docs/checkpoint-format.md);
  // prioritised, also their priorities (replay/priority, float64) and the
  // largest so far (replay/max_priority).
  void AddTo(nn::TensorArchive* archive) const;
  // Restores from an archive written by AddTo; fails naming the tensor on a
  // shape mismatch or, prioritised, on an archive without priorities (the
  // buffer is then partly overwritten: discard it).
  absl::Status ReadFrom(const nn::TensorArchive& archive);

 private:
  // Reads one column of every sampled field: sample j <- slot i.
  void Gather(int j, int64_t i, Batch* b) const;
  void Resize(int n, Batch* b) const;

  int64_t capacity_ = 0, size_ = 0, next_ = 0;
  MatrixF obs_, critic_obs_, action_, reward_, discount_, next_obs_, next_critic_obs_, done_;
  std::optional<ReplayPriorities> priorities_;
};

}  // namespace aeropilot::ddpg
