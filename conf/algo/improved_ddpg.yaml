# The paper's method: continuous reward, 5 nearest obstacles, prioritized replay,
# two collectors (start->goal and goal->start) into one buffer, noise variance ~ 1/step.
# The paper's Table 3 is not in its text: these defaults are ours (see README).
name: improved_ddpg
label: Improved DDPG
collectors: 2
actor_hidden: [128, 128]
critic_hidden: [128, 128]
activation: relu
actor_lr: 1.0e-4
critic_lr: 1.0e-3
gamma: 0.99
tau: 0.005
batch_size: 256
buffer_size: 200000
warmup_frames: 2000
updates_per_frame: 1.0
noise:
  schedule: inverse_step
  scale: 0.5
  floor: 0.1
  decay_steps: 2000.0
per:
  alpha: 0.6
  beta: 0.4
  beta_end: 1.0
  eps: 1.0e-6
