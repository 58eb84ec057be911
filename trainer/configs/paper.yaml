# The paper's DDPG recipe read literally (Sections II and V, Tables "Network
# layer size", "Normalisation constants", "Hyper parameter settings").
# Known not to learn to track on this model (issue 6, docs/results.md).
name: paper
seed: 1
episodes: 1000                  # maximum permissible episodes
env:
  reward: shaped                # error against the shaped reference (Eq. 24)
  action_mode: gains            # DDPG learns (K_DC, K_A, K_I, K_g) of the three-loop autopilot
  initial: random               # alpha0, M0, h0 uniform over the flight envelope
  command_mps2: 100
  substeps: 5
  max_steps: 200                # maximum permissible steps (2 s at Ts = 0.01 s)
parallel:
  episodes_per_worker: 16       # not in the paper: episodes in flight per Session stream
  workers_per_target: 1
observation:
  normalise: true               # (alpha, M, h) / (20 deg, 4, 14000 m)
  critic: policy                # the critic sees the actor's observation
action_map: paper               # tanh(z) * (3, 0.05, 100, 2)
network:
  actor_hidden: [64, 64]        # actor 3-64-64-4, ReLU, tanh output
  critic_hidden: [64, 64]       # critic 7-64-64-1, ReLU, [obs; action] at the input
  actor_output_init_scale: 1.0  # Glorot everywhere (MATLAB default)
agent:
  gamma: 0.99
  tau: 0.001
  actor_learning_rate: 0.001
  critic_learning_rate: 0.001
  learning_rate_schedule: constant  # constant | linear | cosine: both rates over the run's updates
  learning_rate_final_fraction: 0.1 # linear, cosine: the rates' factor at the last update
  l2: 0.006                     # on weights, both networks
  grad_clip_norm: 1.0           # per parameter tensor (MATLAB l2norm threshold)
  batch_size: 64
  replay_capacity: 500000
  prioritised_replay: false     # proportional prioritised replay (docs/trainer.md), options below
  priority_alpha: 0.6           # p^alpha, p = |TD error| + epsilon; 0 is uniform
  priority_beta0: 0.4           # importance-sampling exponent at the first update, then to 1
  priority_epsilon: 1.0e-6
  updates_per_step: 1
  n_step: 1                     # decisions a transition's return spans before it bootstraps
  warmup_steps: 0
  critic_warmup_updates: 0
  twin_critics: false
  target_noise: 0.0
  actor_delay: 1
noise:                          # Ornstein-Uhlenbeck, MATLAB semantics, on the normalised action
  type: ou                      # ou | gaussian (i.i.d. N(0, sigma) per decision, same schedule)
  mean: 0.0
  theta: 0.15                   # mean attraction constant
  sigma: [0.1]
  sigma_decay: 1.0e-6
  sigma_min: 0.0
  dt: 0.01
divergence:                     # not in the paper: |alpha| > 60 deg or a non-finite state ends
                                # the episode; every step reward is floored at -penalty_per_step
  alpha_max_deg: 60             # ends the episode with -10 per remaining step
  penalty_per_step: 10          # (both sent to the env server as the episode options
                                # alpha_limit_deg, reward_floor, diverged_step_reward)
  bootstrap_on_truncation: true # the 200-step limit is a time limit, not a terminal state
checkpoint:
  every_episodes: 200           # whole state (state.apck) for --resume
  snapshot_every_episodes: 50   # actor snapshots actors/actor_<n>.apck
  save_replay: true
run:
  average_window: 30
  max_wall_s: 0
  server_loss_timeout_s: 60
