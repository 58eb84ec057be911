name: paper_no_normalisation
seed: 4
episodes: 1000
env:
  reward: shaped
  action_mode: gains
  initial: random
  alpha0_deg: 0
  mach0: 3
  h0_m: 10000
  command_mps2: 100
  substeps: 5
  max_steps: 200
parallel:
  episodes_per_worker: 16
  workers_per_target: 1
observation:
  normalise: false
  offset: []
  scale: []
  critic: policy
action_map: paper
network:
  actor_hidden: [64, 64]
  critic_hidden: [64, 64]
  actor_output_init_scale: 1
  initial_gains: []
  pretrain_table: ""
  pretrain_steps: 2000
  pretrain_learning_rate: 0.001
agent:
  gamma: 0.98999999999999999
  tau: 0.001
  actor_learning_rate: 0.001
  critic_learning_rate: 0.001
  l2: 0.0060000000000000001
  grad_clip_norm: 1
  batch_size: 64
  replay_capacity: 500000
  updates_per_step: 1
  action_repeat: 1
  warmup_steps: 0
  critic_warmup_updates: 0
  twin_critics: false
  target_noise: 0
  target_noise_clip: 0.5
  actor_delay: 1
noise:
  type: ou
  mean: 0
  theta: 0.14999999999999999
  sigma: [0.10000000000000001]
  sigma_decay: 9.9999999999999995e-07
  sigma_min: 0
  dt: 0.01
divergence:
  alpha_max_deg: 60
  penalty_per_step: 10
  bootstrap_on_truncation: true
checkpoint:
  every_episodes: 200
  snapshot_every_episodes: 50
  save_replay: true
run:
  average_window: 30
  max_wall_s: 0
  server_loss_timeout_s: 60
