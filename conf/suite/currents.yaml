# @package suite
# 100 held-out current maps: 10-20 static obstacles and 1-3 Rankine vortices on the map's shortest
# path plus a drift, current speeds 0.2 to 0.6 m/s (at most 0.6 x the boat's top speed;
# random_current, usv_torchrl/scenario/currents.py):
#   python -m usv_torchrl.evaluate checkpoint=apf_route suite=currents
name: currents
files: null
generator: currents
n_maps: 100
seed: 2028
size: [20.0, 20.0]
n_obstacles: [10, 20]
kinds: [circle, rect, triangle]
radius_range: [0.4, 1.5]
traffic: null
current: {n_vortices: [1, 3], speed_range: [0.2, 0.6]}
