# @package suite
# 41 start/goal pairs in 14 real harbours, fjords, river mouths and archipelagos on six continents,
# 2 km crops of the OpenStreetMap land polygons (OpenStreetMap contributors, ODbL), made by
# `python -m usv_torchrl.scenario from-chart` (scripts/make_real_waters.py writes
# conf/suites/real_waters/*.yaml; docs/scenarios.md, "Real waters"). The paths are 0.6-2 km long:
# max_steps gives the rollout room, twice the longest reference path at the paper boat's 1 m/s
# (max_steps= on the command line overrides it):
#   python -m usv_torchrl.evaluate checkpoint=apf_route suite=real_waters
name: real_waters
files: suites/real_waters
generator: null
n_maps: 0
traffic: null
current: null
max_steps: 4000
# The route-guided policies' route margin (apf_route, the generalists; 0.4 m on the 20 m training
# maps, where the route only rounds small obstacles): here coasts run beside the route for hundreds
# of metres, and a route inside the prior potential field's repulsion range (its
# influence_distance, 1.0 m) has the field push the boat off it the whole way. 1.0 m keeps the
# route out of that range (guidance_margin= on the command line overrides it; docs/scenarios.md,
# "Real waters", has the suite at 0.4, 0.7, 1.0 and 1.5 m).
guidance_margin: 1.0
