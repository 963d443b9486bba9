# @package _global_
# The local-only generalist (issue 5, first model): algo=generalist on scenario=random (a pool of 2000 generated 20x20
# maps with 20-40 mixed obstacles, a new map per boat at every reset), a frame budget instead of
# an episode count, 50 held-out maps at every evaluation.
# The policy sees only its observation (no route guidance): see +experiment=generalist for the
# route-guided one. Run: python -m usv_torchrl.train +experiment=generalist_local
defaults:
  - override /scenario: random
  - override /algo: generalist

episodes: 1000000  # the frame budget ends the run
frames: 400000
eval:
  interval_episodes: 1000
  suite_maps: 50
checkpoint:
  interval_episodes: 1000
hydra:
  run:
    dir: outputs/generalist_local/${now:%Y-%m-%d_%H-%M-%S}_s${seed}
