# @package _global_
# The route-guided generalist for water with traffic (issue 13): +experiment=generalist with 2-8
# seeded vessels on every map of the pool (random_traffic on its line start -> goal: head-on, crossing,
# overtaking encounters, usv_torchrl/scenario/traffic.py), the 3 nearest vessels in the
# observation (offset, relative velocity, CPA, TCPA, hull), and as the residual actor's prior the
# potential field with moving obstacles (the apf_moving baseline: vessels repel from their
# predicted positions, straight to starboard when the boat must give way), so the learned
# correction starts from a controller that already sees the vessels. The maps are those of the
# traffic suite (10-20 obstacles; suite=traffic uses seed 2027, the pool seed 0). No currents (the
# shipped models/generalist_traffic.pt was trained so); among currents too:
# scenario.generator.current={speed_range:[0.2,0.6]} env.observe_current=true (docs/scenarios.md).
# Run: python -m usv_torchrl.train +experiment=generalist_traffic
defaults:
  - generalist
  - _self_

scenario:
  generator:
    n_obstacles: [10, 20]
    traffic: {n_vessels: [2, 8]}
env:
  k_vessels: 3
algo:
  name: generalist_traffic
  label: Generalist (route-guided, traffic)
hydra:
  run:
    dir: outputs/generalist_traffic/${now:%Y-%m-%d_%H-%M-%S}_s${seed}
