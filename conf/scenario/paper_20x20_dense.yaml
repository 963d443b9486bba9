# paper_20x20_dense: paper_20x20 plus 20 more unit cells (the last 20 obstacles), drawn by
# scripts/make_presets.py (seed 1) with gaps >= 1.0 m (or a shared edge) to every obstacle
# and to the edge (or touching it) and >= 1.5 m clearance around start (0, 0) and goal (19, 19).
name: paper_20x20_dense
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
- rect: {min: [15.0, 19.0], max: [16.0, 20.0]}
- rect: {min: [0.0, 2.0], max: [1.0, 3.0]}
- rect: {min: [4.0, 6.0], max: [5.0, 7.0]}
- rect: {min: [17.0, 8.0], max: [18.0, 9.0]}
- rect: {min: [5.0, 16.0], max: [6.0, 17.0]}
- rect: {min: [12.0, 10.0], max: [13.0, 11.0]}
- rect: {min: [17.0, 15.0], max: [18.0, 16.0]}
- rect: {min: [16.0, 10.0], max: [17.0, 11.0]}
- rect: {min: [2.0, 6.0], max: [3.0, 7.0]}
- rect: {min: [19.0, 2.0], max: [20.0, 3.0]}
- rect: {min: [7.0, 8.0], max: [8.0, 9.0]}
- rect: {min: [18.0, 4.0], max: [19.0, 5.0]}
- rect: {min: [10.0, 5.0], max: [11.0, 6.0]}
- rect: {min: [0.0, 15.0], max: [1.0, 16.0]}
- rect: {min: [2.0, 19.0], max: [3.0, 20.0]}
- rect: {min: [14.0, 19.0], max: [15.0, 20.0]}
- rect: {min: [5.0, 10.0], max: [6.0, 11.0]}
- rect: {min: [18.0, 5.0], max: [19.0, 6.0]}
- rect: {min: [14.0, 3.0], max: [15.0, 4.0]}
- rect: {min: [6.0, 19.0], max: [7.0, 20.0]}
