# @package _global_
# DQN, the discrete-action baseline of the paper's Table 4 (usv_torchrl/algorithms/dqn.py): the
# continuous [steering, propulsion] action replaced by a steering_levels x throttle_levels grid
# (algo.dqn), epsilon-greedy exploration annealed linearly, double DQN with a soft-updated target
# network (algo.tau) and Adam (algo.dqn.lr).
#
# The paper runs each baseline under its own setting but does not say precisely which reward its
# DQN used. We give it the sparse reward of Eq. 4, the reward of the paper's "original" baselines
# (as conf/algo/ddpg.yaml does for the original DDPG), with every obstacle in the observation (no
# region restriction), uniform replay (alpha = 0, as in the DQN the paper compares against) and one
# collector from the start. Network widths (algo.critic_hidden for the Q network), gamma, tau and
# batch size are the schema defaults shared with the DDPG presets, so the comparison is fair.
# Global package, as conf/algo/ddpg.yaml: algo=dqn sets the baseline's reward and observation too.
defaults:
  - dqn_config@algo
  - _self_
algo:
  collectors: 1
  per:
    alpha: 0.0
    beta: 1.0
env:
  reward: sparse
  k_nearest: null
