# @package _global_
# The local-only generalist, the first model of "one policy for maps it never saw" (RESULTS.md
# "Beyond the paper"): algo=generalist on scenario=random (a pool of 2000 generated 20x20 maps
# with 20-40 mixed obstacles, a new map per boat at every reset), a frame budget instead of an
# episode count, 50 held-out maps at every evaluation. The env of this training: a wider view
# (8 nearest obstacles), more boats per batch for map diversity, and a collision penalty and goal
# reward of 25 (the paper's 5 and 10 are small beside the 5 per metre of progress its heading
# term pays).
# The policy sees only its observation (no route guidance): see +experiment=generalist for the
# route-guided one, which extends this file. Run: python -m usv_torchrl.train +experiment=generalist_local
defaults:
  - override /scenario: random
  - override /algo: generalist

episodes: 1000000  # the frame budget ends the run
frames: 400000
env:
  k_nearest: 8
  num_envs: 32
  collision_penalty: -25.0
  goal_reward: 25.0
  heading_weight: 5.0  # the paper's weights, as the shipped model was trained
  step_cost: -0.1
eval:
  interval_episodes: 1000
  suite_maps: 50
checkpoint:
  interval_episodes: 1000
hydra:
  run:
    dir: outputs/generalist_local/${now:%Y-%m-%d_%H-%M-%S}_s${seed}
