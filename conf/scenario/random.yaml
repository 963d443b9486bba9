# random: procedurally generated 20 x 20 maps, 20-40 mixed obstacles (usv_torchrl/training/map_pool.py).
# The run builds a pool of `n_maps` solvable maps with the seeded generator; every reset draws a
# new map per boat from it. Periodic evaluations use `eval.suite_maps` held-out maps (other seeds).
name: random
generator:
  n_maps: 2000
  seed: 0
  size: [20.0, 20.0]
  n_obstacles: [20, 40]
  kinds: [circle, rect, triangle]
  radius_range: [0.4, 1.5]   # circle radius, rect half-side, triangle circumradius (m)
  start: null                # null: (1, 1); "random": drawn per map; or [x, y]
  goal: null                 # null: (W - 1, H - 1); "random"; or [x, y]
  clearance: 1.0             # obstacles keep this far from start and goal (m)
  goal_radius: 0.5
  safety_radius: 0.0
  min_passage: 0.0           # > 0: a route from start to goal through gaps at least this wide (m)
  traffic: null              # or vessels on every map: random_traffic's arguments
                             # (usv_torchrl/scenario/traffic.py), e.g. {n_vessels: [2, 8]}
  current: null              # or a current on every map: random_current's arguments
                             # (usv_torchrl/scenario/currents.py), e.g. {speed_range: [0.2, 0.6]}
  failure_maps: null         # or a share of the pool made of maps a traffic baseline fails
                             # (docs/scenarios.md), e.g. {policy: vo_current, share: 0.5}
