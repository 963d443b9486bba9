# @package _global_
# The generalist for moving and flowing water (issue 13): +experiment=generalist_traffic with a
# current on every map of the pool as well (random_current: 1-3 Rankine vortices on the map's
# shortest path plus a drift, 0.2-0.6 m/s, the currents suite's distribution; a map's vessels are
# the same with or without it), the flow sensor in the observation, all 8 vessel slots of the
# traffic baselines, and as the residual actor's prior the velocity-obstacle planner over ground
# (the vo_current baseline: vo with the flow sensor's current added to its candidates' velocities,
# the best classical planner on traffic + currents; vo itself until 2026-12-23, RESULTS.md)
# instead of the moving potential field. The prior is computed once per stored transition
# (algo.residual.cache_prior), not twice in every update.
# Run: python -m usv_torchrl.train +experiment=generalist_water
defaults:
  - generalist_traffic
  - _self_

scenario:
  generator:
    current: {n_vortices: [1, 3], speed_range: [0.2, 0.6]}
env:
  k_vessels: 8
  observe_current: true
algo:
  name: generalist_water
  label: Generalist (route-guided, traffic and currents, VO-over-ground prior)
  residual:
    prior: velocity_obstacle
    vo_params: {current_aware: true}
    cache_prior: true
hydra:
  run:
    dir: outputs/generalist_water/${now:%Y-%m-%d_%H-%M-%S}_s${seed}
