# @package _global_
# The generalist (issue 5): algo=generalist on scenario=random (a pool of 2000 generated 20x20
# maps with 20-40 mixed obstacles, a new map per boat at every reset), a frame budget instead of
# an episode count, 50 held-out maps at every evaluation.
# Run: python -m usv_torchrl.train +experiment=generalist   (README "Beyond the paper")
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
    dir: outputs/generalist/${now:%Y-%m-%d_%H-%M-%S}_s${seed}
