# paper_triangles: the paper_20x20 cells plus 5 triangles (the last 5 obstacles, circumradius
# 0.8-1.2 m) within 3 m of the line from start (5, 15) to goal (19, 2.5); gaps >= 1.0 m to the
# cells and the edge, >= 1.5 m clearance around start and goal (scripts/make_presets.py, seed 0).
name: paper_triangles
size: [20.0, 20.0]
start: [5.0, 15.0]
goal: [19.0, 2.5]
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
- polygon: [[13.19, 7.56], [14.14, 5.88], [15.12, 7.54]]
- polygon: [[13.82, 2.47], [13.5, 3.87], [12.45, 2.89]]
- polygon: [[7.73, 13.32], [7.13, 11.88], [8.67, 12.08]]
- polygon: [[16.31, 5.21], [17.7, 3.8], [18.22, 5.71]]
- polygon: [[14.14, 9.36], [15.35, 8.56], [15.43, 10.01]]
