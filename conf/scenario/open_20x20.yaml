# open_20x20: open water, no obstacles, start (0, 0), goal (19, 19); the shortest path is the
# straight line (26.87 m). Used by tests and as a sanity check.
name: open_20x20
size: [20.0, 20.0]
start: [0.0, 0.0]
goal: [19.0, 19.0]
goal_radius: 0.5
safety_radius: 0.0
obstacles: []
