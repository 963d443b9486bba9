# @package suite
# The default suite: generated held-out maps of static obstacles, off until suite.n_maps > 0
# (random_scenarios' arguments, usv_torchrl/scenario/generator.py):
#   python -m usv_torchrl.evaluate checkpoint=apf_route suite.n_maps=200 [suite.seed=2026]
name: generated
files: null
generator: obstacles
n_maps: 0
seed: 2026
size: [20.0, 20.0]
n_obstacles: [20, 40]
kinds: [circle, rect, triangle]
radius_range: [0.4, 1.5]
traffic: null
current: null
