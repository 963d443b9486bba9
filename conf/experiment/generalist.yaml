# @package _global_
# The route-guided generalist (RESULTS.md "Beyond the paper"): the local-only generalist
# (+experiment=generalist_local: algo=generalist on scenario=random, its env and run length),
# with the goal features of the observation pointing 1.5 m along each map's planned route
# (env.guidance=route: usv_torchrl/planning/route.py) instead of straight at the goal. The global
# plan resolves what a local view cannot (which side of an obstacle leads on); the residual actor
# (potential field toward the route point + learned correction) does the control under the
# boat's limits. Prior gains tuned on 400 maps of seed 7 (not the evaluation seed), see
# docs/baselines.md. Run: python -m usv_torchrl.train +experiment=generalist
defaults:
  - generalist_local
  - _self_

env:
  guidance: route
  guidance_lookahead: 1.5
  guidance_margin: 0.4
algo:
  name: generalist_route
  label: Generalist (route-guided)
  residual:
    prior_gains:
      repulsive_gain: 0.2
      influence_distance: 1.0
hydra:
  run:
    dir: outputs/generalist/${now:%Y-%m-%d_%H-%M-%S}_s${seed}
