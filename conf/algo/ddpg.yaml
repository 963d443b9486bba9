# @package _global_
# The original DDPG the paper compares against (Table 4): the sparse reward of Eq. 4, every
# obstacle in the observation (no region restriction), uniform replay, one collector from the
# start, constant Gaussian exploration. Networks and optimizer settings are improved_ddpg's
# (the schema defaults), so the comparison is fair.
# Global package: the baseline's definition includes its reward and observation, so
# algo=ddpg sets those two env keys as well (the one exception to the preset rule, see AlgoConfig
# in usv_torchrl/config.py).
defaults:
  - ddpg_config@algo
  - _self_
algo:
  name: ddpg
  label: DDPG (original)
  collectors: 1
  n_steps: 1  # TD(0) and a plain critic: the original DDPG
  critic_layer_norm: false
  warmup_frames: 2000  # random warm-up, no demonstrations
  updates_per_frame: 1.0  # one update per step, as DDPG has it
  eval_actor: online  # its greedy evaluations sail the online actor
  imitation:
    demo_frames: 0
    enabled: false  # no labels, no cloning term
  noise:
    schedule: constant
    scale: 0.2
    arrived_scale: 1.0  # the original DDPG's noise does not follow the evaluations
  per:
    alpha: 0.0
    beta: 1.0
env:
  reward: sparse
  k_nearest: null
