# @package suite
# 41 start/goal pairs in 14 real harbours, fjords, river mouths and archipelagos on six continents,
# 2 km crops of the OpenStreetMap land polygons (OpenStreetMap contributors, ODbL), made by
# `python -m usv_torchrl.scenario from-chart` (scripts/make_real_waters.py writes
# conf/suites/real_waters/*.yaml; docs/scenarios.md, "Real waters"). The paths are 0.6-2 km long:
# give the rollout room, twice the longest reference path at the paper boat's 1 m/s:
#   python -m usv_torchrl.evaluate checkpoint=apf_route suite=real_waters max_steps=4000
name: real_waters
files: suites/real_waters
generator: null
n_maps: 0
traffic: null
current: null
