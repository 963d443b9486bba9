# @package _global_
# Beyond the paper (issue 5): one policy for maps it never saw. The paper's learner (DDPG with
# prioritized replay, forward and backward boats into one buffer) trains a residual actor: the
# potential-field controller (usv_torchrl/planning/potential_field.py, from the same observation)
# plus a learned correction kept small by a penalty unless the critic says otherwise
# (usv_torchrl/agents/residual.py). A wider view (8 nearest obstacles), more boats per batch for
# map diversity, and a collision penalty and goal reward of 25 (the paper's 5 and 10 are small
# beside the 5 per metre of progress its heading term pays). Use with scenario=random
# (+experiment=generalist, route-guided; +experiment=generalist_local, without the route): a new
# generated map per boat at every reset. README "Beyond the paper".
algo:
  name: generalist
  label: Generalist (random maps)
  family: ddpg
  collectors: 2
  actor_hidden: [256, 256]
  critic_hidden: [256, 256]
  actor_lr: 5.0e-5
  critic_lr: 1.0e-3
  gamma: 0.99
  tau: 0.005
  batch_size: 256
  buffer_size: 500000
  warmup_frames: 0  # the controller is a sensible policy from the first step
  updates_per_frame: 0.5
  actor_start_updates: 2500  # the critic learns the controller's value first
  noise:
    schedule: inverse_step
    scale: 0.2
    floor: 0.05
    decay_steps: 4000.0
  per:
    alpha: 0.6
    beta: 0.4
    beta_end: 1.0
  residual:
    enabled: true
    scale: 0.5
    penalty: 1.0
env:
  k_nearest: 8
  num_envs: 32
  collision_penalty: -25.0
  goal_reward: 25.0
