# Beyond the paper: one policy for maps it never saw (RESULTS.md "Beyond the paper"). The paper's
# learner (DDPG with prioritized replay, forward and backward boats into one buffer) trains a
# residual actor: the potential-field controller (usv_torchrl/controllers/potential_field.py,
# from the same observation) plus a learned correction kept small by a penalty unless the critic
# says otherwise (usv_torchrl/agents/residual.py). Wider networks, a slower actor, a larger buffer
# and no random warm-up; what the training maps and the env look like (scenario=random, 8 nearest
# obstacles, more boats, larger penalties, route guidance) is set by +experiment=generalist
# (route-guided) and +experiment=generalist_local (without the route).
defaults:
  - ddpg_config
  - _self_
name: generalist
label: Generalist (random maps)
actor_hidden: [256, 256]
critic_hidden: [256, 256]
actor_lr: 5.0e-5
buffer_size: 500000
warmup_frames: 0  # the controller is a sensible policy from the first step
imitation:
  demo_frames: 0  # the residual actor starts from the controller instead
  enabled: false  # no labels, no cloning term: the critic trains the correction
updates_per_frame: 0.5
actor_start_updates: 2500  # the critic learns the controller's value first
# TD(0) and a plain critic, as the shipped model was trained (models/generalist.pt)
n_steps: 1
critic_layer_norm: false
eval_actor: online  # as the shipped models were trained and exported
noise:
  scale: 0.2
  floor: 0.05
  decay_steps: 4000.0
  arrived_scale: 1.0  # as the shipped models were trained
residual:
  enabled: true
  scale: 0.5
  penalty: 1.0
