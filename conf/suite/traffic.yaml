# @package suite
# 200 held-out random-traffic maps: 10-20 static obstacles and 2-8 constant-course vessels per map,
# every encounter kind equally likely, each vessel on a collision course with the map's shortest
# path (random_traffic, usv_torchrl/scenario/traffic.py; seeds other than training's):
#   python -m usv_torchrl.evaluate checkpoint=apf_route suite=traffic
name: traffic
files: null
generator: traffic
n_maps: 200
seed: 2027
size: [20.0, 20.0]
n_obstacles: [10, 20]
kinds: [circle, rect, triangle]
radius_range: [0.4, 1.5]
traffic: {n_vessels: [2, 8]}
current: null
