# The default recipe: the paper's agent and tables, plus domain knowledge in
# the paper's own spirit and standard practice. Each departure from paper.yaml
# is marked "recipe:" and measured as an ablation in docs/results.md.
name: aeropilot
seed: 1
episodes: 1000
env:
  reward: shaped
  action_mode: gains
  initial: random
  command_mps2: 100
  substeps: 5
  max_steps: 200
parallel:
  episodes_per_worker: 16
  workers_per_target: 1
observation:
  normalise: true               # the paper's (20 deg, 4, 14000 m)
  critic: full_state            # recipe: the critic sees (alpha, q, theta, M, h, delta,
                                # delta_dot, a_z, a_ref, x_I, t); the actor keeps (alpha, M, h)
# recipe: sign-aware map. Under the paper's signs the only stabilising pattern is
# K_DC, K_A, K_I > 0, K_g < 0 (SPEC), so each gain stays on its side; log scales
# because the useful gains span decades (K_I 2-25, K_A 0.001-0.03).
action_map:
  - {name: K_DC, low: 0.3, high: 3.0, scale: log}
  - {name: K_A, low: 0.0005, high: 0.05, scale: log}
  - {name: K_I, low: 0.5, high: 100.0, scale: log}
  - {name: K_g, low: -2.0, high: -0.02, scale: log}
network:
  actor_hidden: [64, 64]
  critic_hidden: [64, 64]
  actor_output_init_scale: 0.01  # recipe: start as a near-constant policy ...
  initial_gains: [1.2, 0.01, 5.0, -0.25]  # ... at textbook three-loop gains (SPEC; about -18)
agent:
  gamma: 0.99
  tau: 0.005                    # recipe: faster targets (TD3 default)
  actor_learning_rate: 0.0001   # recipe: the actor moves 10x slower than the critic
  critic_learning_rate: 0.001
  l2: 0.0001                    # recipe: light L2 (6e-3 pulls the actor to its bias)
  grad_clip_norm: 1.0
  batch_size: 64
  replay_capacity: 500000
  updates_per_step: 1           # per control step, as the paper
  action_repeat: 10             # recipe: a decision holds the gains for 10 control steps
                                # (0.1 s, the agent's sample time); gamma 0.99 per step
  warmup_steps: 20000           # recipe: 100 episodes of the warm-start policy before any update
  critic_warmup_updates: 20000  # recipe: critics learn the warm-start policy's value first
  # TD3's twin critics, target smoothing and delayed actor updates were tried and
  # did not help here (docs/results.md, ablation "+ TD3 options"): plain DDPG, as the paper.
  twin_critics: false
  target_noise: 0.0
  target_noise_clip: 0.1
  actor_delay: 1
noise:                          # OU, MATLAB semantics, on the normalised action u
  mean: 0.0
  theta: 0.15
  sigma: [0.05]                 # recipe: sized to the stability margins (see results)
  sigma_decay: 1.0e-6
  sigma_min: 0.0
  dt: 0.1                       # the agent's sample time (10 x 0.01 s)
divergence:
  alpha_max_deg: 60
  penalty_per_step: 10
  bootstrap_on_truncation: true
checkpoint:
  every_episodes: 200           # whole state (state.apck) for --resume
  snapshot_every_episodes: 50   # actor snapshots actors/actor_<n>.apck
  save_replay: true
run:
  average_window: 30
  max_wall_s: 0
  server_loss_timeout_s: 60
