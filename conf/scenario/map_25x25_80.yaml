# map_25x25_80: 25 x 25 m, start (0, 0), goal (24, 24), 80 obstacles: 8 circles (radius
# 0.5-0.8 m, centres on the half-integer grid) and 72 unit cells on the integer grid; gaps
# >= 1.0 m (or a shared edge) between obstacles and to the edge (or touching it), >= 1.5 m clearance around start
# and goal (scripts/make_presets.py, seed 0).
name: map_25x25_80
size: [25.0, 25.0]
start: [0.0, 0.0]
goal: [24.0, 24.0]
goal_radius: 0.5
safety_radius: 0.0
obstacles:
- circle: {center: [13.5, 7.5], radius: 0.69}
- circle: {center: [16.5, 22.5], radius: 0.74}
- circle: {center: [21.5, 5.5], radius: 0.72}
- circle: {center: [12.5, 11.5], radius: 0.59}
- circle: {center: [13.5, 16.5], radius: 0.7}
- circle: {center: [19.5, 10.5], radius: 0.68}
- circle: {center: [10.5, 8.5], radius: 0.66}
- circle: {center: [7.5, 8.5], radius: 0.67}
- rect: {min: [17.0, 14.0], max: [18.0, 15.0]}
- rect: {min: [8.0, 22.0], max: [9.0, 23.0]}
- rect: {min: [6.0, 5.0], max: [7.0, 6.0]}
- rect: {min: [17.0, 15.0], max: [18.0, 16.0]}
- rect: {min: [1.0, 2.0], max: [2.0, 3.0]}
- rect: {min: [9.0, 20.0], max: [10.0, 21.0]}
- rect: {min: [7.0, 5.0], max: [8.0, 6.0]}
- rect: {min: [19.0, 21.0], max: [20.0, 22.0]}
- rect: {min: [16.0, 8.0], max: [17.0, 9.0]}
- rect: {min: [14.0, 3.0], max: [15.0, 4.0]}
- rect: {min: [22.0, 19.0], max: [23.0, 20.0]}
- rect: {min: [17.0, 5.0], max: [18.0, 6.0]}
- rect: {min: [19.0, 1.0], max: [20.0, 2.0]}
- rect: {min: [24.0, 4.0], max: [25.0, 5.0]}
- rect: {min: [23.0, 2.0], max: [24.0, 3.0]}
- rect: {min: [15.0, 14.0], max: [16.0, 15.0]}
- rect: {min: [22.0, 16.0], max: [23.0, 17.0]}
- rect: {min: [1.0, 9.0], max: [2.0, 10.0]}
- rect: {min: [19.0, 23.0], max: [20.0, 24.0]}
- rect: {min: [11.0, 23.0], max: [12.0, 24.0]}
- rect: {min: [4.0, 12.0], max: [5.0, 13.0]}
- rect: {min: [1.0, 10.0], max: [2.0, 11.0]}
- rect: {min: [8.0, 24.0], max: [9.0, 25.0]}
- rect: {min: [20.0, 18.0], max: [21.0, 19.0]}
- rect: {min: [10.0, 13.0], max: [11.0, 14.0]}
- rect: {min: [5.0, 19.0], max: [6.0, 20.0]}
- rect: {min: [7.0, 18.0], max: [8.0, 19.0]}
- rect: {min: [18.0, 17.0], max: [19.0, 18.0]}
- rect: {min: [4.0, 2.0], max: [5.0, 3.0]}
- rect: {min: [3.0, 18.0], max: [4.0, 19.0]}
- rect: {min: [21.0, 0.0], max: [22.0, 1.0]}
- rect: {min: [2.0, 21.0], max: [3.0, 22.0]}
- rect: {min: [2.0, 24.0], max: [3.0, 25.0]}
- rect: {min: [20.0, 23.0], max: [21.0, 24.0]}
- rect: {min: [9.0, 3.0], max: [10.0, 4.0]}
- rect: {min: [9.0, 22.0], max: [10.0, 23.0]}
- rect: {min: [8.0, 5.0], max: [9.0, 6.0]}
- rect: {min: [22.0, 20.0], max: [23.0, 21.0]}
- rect: {min: [24.0, 6.0], max: [25.0, 7.0]}
- rect: {min: [16.0, 11.0], max: [17.0, 12.0]}
- rect: {min: [17.0, 1.0], max: [18.0, 2.0]}
- rect: {min: [4.0, 15.0], max: [5.0, 16.0]}
- rect: {min: [12.0, 0.0], max: [13.0, 1.0]}
- rect: {min: [7.0, 0.0], max: [8.0, 1.0]}
- rect: {min: [2.0, 18.0], max: [3.0, 19.0]}
- rect: {min: [3.0, 12.0], max: [4.0, 13.0]}
- rect: {min: [12.0, 21.0], max: [13.0, 22.0]}
- rect: {min: [15.0, 1.0], max: [16.0, 2.0]}
- rect: {min: [5.0, 10.0], max: [6.0, 11.0]}
- rect: {min: [5.0, 22.0], max: [6.0, 23.0]}
- rect: {min: [5.0, 5.0], max: [6.0, 6.0]}
- rect: {min: [19.0, 7.0], max: [20.0, 8.0]}
- rect: {min: [20.0, 14.0], max: [21.0, 15.0]}
- rect: {min: [19.0, 20.0], max: [20.0, 21.0]}
- rect: {min: [1.0, 14.0], max: [2.0, 15.0]}
- rect: {min: [12.0, 20.0], max: [13.0, 21.0]}
- rect: {min: [20.0, 15.0], max: [21.0, 16.0]}
- rect: {min: [0.0, 21.0], max: [1.0, 22.0]}
- rect: {min: [23.0, 1.0], max: [24.0, 2.0]}
- rect: {min: [14.0, 20.0], max: [15.0, 21.0]}
- rect: {min: [2.0, 0.0], max: [3.0, 1.0]}
- rect: {min: [6.0, 16.0], max: [7.0, 17.0]}
- rect: {min: [19.0, 3.0], max: [20.0, 4.0]}
- rect: {min: [10.0, 1.0], max: [11.0, 2.0]}
- rect: {min: [7.0, 12.0], max: [8.0, 13.0]}
- rect: {min: [17.0, 19.0], max: [18.0, 20.0]}
- rect: {min: [0.0, 7.0], max: [1.0, 8.0]}
- rect: {min: [14.0, 24.0], max: [15.0, 25.0]}
- rect: {min: [18.0, 7.0], max: [19.0, 8.0]}
- rect: {min: [1.0, 4.0], max: [2.0, 5.0]}
- rect: {min: [6.0, 22.0], max: [7.0, 23.0]}
- rect: {min: [24.0, 18.0], max: [25.0, 19.0]}
