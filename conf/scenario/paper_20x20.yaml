# paper_20x20: 20 x 20 m, start (0, 0), goal (19, 19), in the spirit of the paper's Figure 8
# (the figure's exact cells are not given in the text). Layout (scripts/make_presets.py,
# paper_layout(seed=64)): 3 two-cell walls (2x1 / 1x2 rects) across the diagonal, then
# 27 unit cells (1x1 rects on the integer grid), 8 of them within 2 cells of the diagonal, the
# rest anywhere. Rules: every gap between obstacles, and between an obstacle and the edge of
# the water, is >= 1.5 m or 0 (cells sharing an edge make a longer wall; an obstacle touching
# the edge is a coastline); start, goal and the paper_triangles pair
# (5, 15) / (19, 2.5) are >= 1.5 m from every obstacle. The first seed whose shortest path
# lies in [27.4, 28.4] m (straight line 26.87 m) was kept.
name: paper_20x20
size: [20.0, 20.0]
start: [0.0, 0.0]
goal: [19.0, 19.0]
goal_radius: 0.5
safety_radius: 0.0
obstacles:
- rect: {min: [9.0, 8.0], max: [10.0, 10.0]}
- rect: {min: [14.0, 15.0], max: [16.0, 16.0]}
- rect: {min: [3.0, 2.0], max: [4.0, 4.0]}
- rect: {min: [6.0, 8.0], max: [7.0, 9.0]}
- rect: {min: [11.0, 13.0], max: [12.0, 14.0]}
- rect: {min: [2.0, 2.0], max: [3.0, 3.0]}
- rect: {min: [16.0, 15.0], max: [17.0, 16.0]}
- rect: {min: [9.0, 10.0], max: [10.0, 11.0]}
- rect: {min: [2.0, 3.0], max: [3.0, 4.0]}
- rect: {min: [7.0, 5.0], max: [8.0, 6.0]}
- rect: {min: [14.0, 12.0], max: [15.0, 13.0]}
- rect: {min: [10.0, 13.0], max: [11.0, 14.0]}
- rect: {min: [15.0, 3.0], max: [16.0, 4.0]}
- rect: {min: [17.0, 0.0], max: [18.0, 1.0]}
- rect: {min: [5.0, 8.0], max: [6.0, 9.0]}
- rect: {min: [17.0, 10.0], max: [18.0, 11.0]}
- rect: {min: [11.0, 5.0], max: [12.0, 6.0]}
- rect: {min: [17.0, 7.0], max: [18.0, 8.0]}
- rect: {min: [12.0, 9.0], max: [13.0, 10.0]}
- rect: {min: [11.0, 0.0], max: [12.0, 1.0]}
- rect: {min: [16.0, 19.0], max: [17.0, 20.0]}
- rect: {min: [10.0, 16.0], max: [11.0, 17.0]}
- rect: {min: [12.0, 0.0], max: [13.0, 1.0]}
- rect: {min: [4.0, 12.0], max: [5.0, 13.0]}
- rect: {min: [2.0, 9.0], max: [3.0, 10.0]}
- rect: {min: [0.0, 17.0], max: [1.0, 18.0]}
- rect: {min: [11.0, 19.0], max: [12.0, 20.0]}
- rect: {min: [5.0, 12.0], max: [6.0, 13.0]}
- rect: {min: [12.0, 19.0], max: [13.0, 20.0]}
- rect: {min: [7.0, 16.0], max: [8.0, 17.0]}
