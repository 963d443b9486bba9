# @package _global_
# Beyond the paper (issue 5): one policy for maps it never saw. DDPG with prioritized replay and
# forward and backward boats into one buffer, as improved_ddpg, plus a demonstrator on the
# training maps (shortest path + pure pursuit, usv_torchrl/planning/path_follower.py) that labels
# every visited state (DAgger) and regularises the actor (TD3+BC-style term), a wider view
# (8 nearest obstacles) and more boats per batch for map diversity. Use with scenario=random
# (or +experiment=generalist): a new generated map per boat at every reset.
algo:
  name: generalist
  label: Generalist (random maps)
  collectors: 2
  actor_hidden: [256, 256]
  critic_hidden: [256, 256]
  actor_lr: 3.0e-4
  critic_lr: 1.0e-3
  gamma: 0.99
  tau: 0.005
  batch_size: 256
  buffer_size: 500000
  warmup_frames: 0  # the demonstrations replace the random warm-up
  updates_per_frame: 0.25
  noise:
    schedule: inverse_step
    scale: 0.3
    floor: 0.05
    decay_steps: 4000.0
  per:
    alpha: 0.6
    beta: 0.4
    beta_end: 1.0
  imitation:
    enabled: true
    demo_frames: 100000
    demo_noise: 0.3
    pretrain_updates: 5000
    bc_weight: 1.0
    rl_weight: 1.0
    margin: 0.4
    lookahead: 1.5
env:
  k_nearest: 8
  num_envs: 32
