// DDPG (Lillicrap et al., as the paper) with the TD3 options (Fujimoto et
// al.): twin critics with the minimum target, target policy smoothing and
// delayed actor and target updates. The actor maps the normalised
// observation to u in [-1, 1]^A (tanh output); the critic sees
// [critic observation; u], i.e. actions in the normalised space.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "trainer/ddpg/learning_rate_schedule.h"
#include "trainer/ddpg/replay_buffer.h"
#include "nn/adam.h"
#include "nn/mlp.h"
#include "nn/tensor_archive.h"

namespace aeropilot::ddpg {

struct AgentOptions {
  int obs_size = 3;
  int critic_obs_size = 3;
  int action_size = 4;
  std::vector<int> actor_hidden = {64, 64};
  std::vector<int> critic_hidden = {64, 64};
  double actor_output_init_scale = 1.0;  // multiplies the actor's last-layer Glorot weights
  std::vector<double> initial_u;         // if set: actor output bias = atanh(initial_u)
  nn::AdamOptions actor_adam;
  nn::AdamOptions critic_adam;
  // Moves both learning rates over the updates (Update sets them each step).
  LearningRateSchedule learning_rate_schedule;
  double tau = 1e-3;
  bool twin_critics = false;
  double target_noise = 0.0;       // std of the target smoothing noise on u (0: off)
  double target_noise_clip = 0.5;
  int actor_delay = 1;             // actor and target updates every this many critic updates
};

struct UpdateStats {
  double critic_loss = 0.0;  // mean 0.5 (Q - y)^2 of the first critic
  double mean_q = 0.0;
  bool actor_updated = false;
};

class Agent {
 public:
  // Preconditions (ParseConfig and ResolveRunSetup check them): sizes > 0,
  // tau in (0, 1], actor_delay >= 1, initial_u empty or
  // one value per action.
  Agent(const AgentOptions& options, uint64_t seed);

  // u = actor(obs) for normalised observations (obs_size x n).
  const nn::MatrixF& Act(const nn::MatrixF& obs);

  // Supervised pre-training before any RL update: `steps` full-batch Adam
  // steps (its own moments, learning rate `learning_rate`, no L2 or clipping)
  // on mean 0.5 |actor(obs) - u|^2 over the columns of `obs` (obs_size x n,
  // normalised) and `u` (action_size x n, in (-1, 1)); the target actor is
  // then set to the fitted actor. The RL optimiser's moments are untouched.
  // Returns the root mean square error per action after the fit.
  double FitActor(const nn::MatrixF& obs, const nn::MatrixF& u, int steps, double learning_rate);

  // One gradient step on a mini-batch, the target of each sample being
  // reward + discount (1 - done) min_k Q'_k (the batch carries each
  // transition's own discount), at the learning rates the schedule gives for
  // updates() updates done. With `train_actor` false only the critics (and
  // their targets) learn: the critic warm-up. A batch with importance-sampling
  // weights (prioritised replay) weights each sample's critic loss by them
  // (every critic's; the actor's step is unweighted).
  UpdateStats Update(const Batch& batch, bool train_actor = true);
  // The first critic's TD errors q - y of the last weighted Update (1 x n),
  // before its step: what prioritised replay sets the priorities from (with
  // twin critics too, the first critic's).
  const nn::MatrixF& td_error() const { return td_error_; }

  const AgentOptions& options() const { return options_; }
  const nn::Mlp& actor() const { return actor_; }
  const nn::Mlp& critic(int k) const { return critics_[k]; }
  int num_critics() const { return static_cast<int>(critics_.size()); }
  int64_t updates() const { return updates_; }

  // Networks, targets, Adam moments and counters (docs/checkpoint-format.md).
  void AddTo(nn::TensorArchive* archive) const;
  // Fails naming the tensor or field when the archive does not hold this
  // agent's networks (other sizes, a missing critic).
  absl::Status ReadFrom(const nn::TensorArchive& archive);

 private:
  // The generator's state as text (std::mt19937_64 stream format).
  std::string RngState() const;
  absl::Status SetRngState(const std::string& text);
  void CriticStep(int k, const nn::MatrixF& input, const nn::MatrixF& y, const nn::MatrixF& weight,
                  UpdateStats* stats);

  AgentOptions options_;
  nn::Mlp actor_, target_actor_;
  std::vector<nn::Mlp> critics_, target_critics_;
  nn::Adam actor_opt_;
  std::vector<nn::Adam> critic_opts_;
  nn::Parameters actor_grad_;
  std::vector<nn::Parameters> critic_grads_;
  std::mt19937_64 rng_;
  std::normal_distribution<float> normal_{0.0f, 1.0f};
  int64_t updates_ = 0;
  // Reused buffers: one update allocates nothing once warm.
  nn::Mlp::Workspace act_ws_, actor_ws_, target_actor_ws_, critic_ws_, target_critic_ws_;
  nn::MatrixF next_u_, target_input_, critic_input_, y_, q_min_, dq_, dinput_, du_;
  nn::MatrixF td_error_;
};

}  // namespace aeropilot::ddpg
