# map_15x15_50: 15 x 15 m, start (0, 0), goal (14, 14), 50 obstacles: 5 circles (radius
# 0.5-0.8 m) and 45 unit cells; gaps >= 0.8 m (or a shared edge) between obstacles and to the edge (or touching
# it), >= 1.5 m clearance around start and goal (scripts/make_presets.py, seed 0). Dense: a
# stress test for obstacle avoidance.
name: map_15x15_50
size: [15.0, 15.0]
start: [0.0, 0.0]
goal: [14.0, 14.0]
goal_radius: 0.5
safety_radius: 0.0
obstacles:
- circle: {center: [8.5, 4.5], radius: 0.69}
- circle: {center: [2.5, 1.5], radius: 0.51}
- circle: {center: [12.5, 3.5], radius: 0.72}
- circle: {center: [7.5, 6.5], radius: 0.59}
- circle: {center: [8.5, 10.5], radius: 0.7}
- rect: {min: [3.0, 9.0], max: [4.0, 10.0]}
- rect: {min: [11.0, 5.0], max: [12.0, 6.0]}
- rect: {min: [6.0, 14.0], max: [7.0, 15.0]}
- rect: {min: [5.0, 10.0], max: [6.0, 11.0]}
- rect: {min: [14.0, 9.0], max: [15.0, 10.0]}
- rect: {min: [12.0, 10.0], max: [13.0, 11.0]}
- rect: {min: [10.0, 5.0], max: [11.0, 6.0]}
- rect: {min: [12.0, 7.0], max: [13.0, 8.0]}
- rect: {min: [5.0, 4.0], max: [6.0, 5.0]}
- rect: {min: [10.0, 13.0], max: [11.0, 14.0]}
- rect: {min: [1.0, 14.0], max: [2.0, 15.0]}
- rect: {min: [10.0, 8.0], max: [11.0, 9.0]}
- rect: {min: [3.0, 4.0], max: [4.0, 5.0]}
- rect: {min: [4.0, 13.0], max: [5.0, 14.0]}
- rect: {min: [3.0, 3.0], max: [4.0, 4.0]}
- rect: {min: [10.0, 9.0], max: [11.0, 10.0]}
- rect: {min: [11.0, 13.0], max: [12.0, 14.0]}
- rect: {min: [8.0, 2.0], max: [9.0, 3.0]}
- rect: {min: [11.0, 0.0], max: [12.0, 1.0]}
- rect: {min: [14.0, 2.0], max: [15.0, 3.0]}
- rect: {min: [14.0, 1.0], max: [15.0, 2.0]}
- rect: {min: [0.0, 5.0], max: [1.0, 6.0]}
- rect: {min: [7.0, 14.0], max: [8.0, 15.0]}
- rect: {min: [2.0, 7.0], max: [3.0, 8.0]}
- rect: {min: [0.0, 6.0], max: [1.0, 7.0]}
- rect: {min: [12.0, 11.0], max: [13.0, 12.0]}
- rect: {min: [3.0, 11.0], max: [4.0, 12.0]}
- rect: {min: [1.0, 10.0], max: [2.0, 11.0]}
- rect: {min: [1.0, 12.0], max: [2.0, 13.0]}
- rect: {min: [5.0, 2.0], max: [6.0, 3.0]}
- rect: {min: [3.0, 7.0], max: [4.0, 8.0]}
- rect: {min: [6.0, 8.0], max: [7.0, 9.0]}
- rect: {min: [10.0, 0.0], max: [11.0, 1.0]}
- rect: {min: [7.0, 0.0], max: [8.0, 1.0]}
- rect: {min: [4.0, 0.0], max: [5.0, 1.0]}
- rect: {min: [1.0, 11.0], max: [2.0, 12.0]}
- rect: {min: [7.0, 12.0], max: [8.0, 13.0]}
- rect: {min: [3.0, 13.0], max: [4.0, 14.0]}
- rect: {min: [12.0, 8.0], max: [13.0, 9.0]}
- rect: {min: [0.0, 8.0], max: [1.0, 9.0]}
- rect: {min: [6.0, 4.0], max: [7.0, 5.0]}
- rect: {min: [12.0, 9.0], max: [13.0, 10.0]}
- rect: {min: [14.0, 0.0], max: [15.0, 1.0]}
- rect: {min: [14.0, 10.0], max: [15.0, 11.0]}
- rect: {min: [6.0, 0.0], max: [7.0, 1.0]}
