# benchmarks/unseen_maps.py: random_scenarios(6, seed=5151, min_passage=0.8), 20-40 circles/rects/triangles
name: unseen_5151_3
size: [20.0, 20.0]
start: [0.0, 0.0]
goal: [19.0, 19.0]
goal_radius: 0.5
safety_radius: 0.0
obstacles:
- circle: {center: [14.31, 9.926], radius: 1.016}
- polygon: [[8.785, 14.714], [7.42, 14.387], [8.272, 13.657]]
- rect: {min: [8.56, 1.897], max: [9.989, 3.555]}
- polygon: [[5.028, 8.356], [3.934, 7.995], [4.331, 7.416]]
- rect: {min: [4.118, 5.161], max: [6.224, 7.863]}
- polygon: [[20.239, 6.714], [20.229, 8.508], [19.103, 8.387]]
- rect: {min: [7.069, 0.848], max: [9.501, 2.14]}
- circle: {center: [2.492, 13.325], radius: 1.173}
- rect: {min: [0.644, 14.172], max: [1.886, 16.482]}
- rect: {min: [10.169, 13.64], max: [12.655, 14.498]}
- circle: {center: [17.365, 8.168], radius: 0.612}
- circle: {center: [19.104, 3.212], radius: 1.162}
- circle: {center: [19.009, 5.206], radius: 0.888}
- circle: {center: [8.487, 2.18], radius: 0.539}
- circle: {center: [16.345, 5.1], radius: 1.301}
- rect: {min: [4.531, 15.511], max: [5.555, 17.956]}
- rect: {min: [2.518, 14.339], max: [4.605, 15.414]}
- circle: {center: [8.164, 14.845], radius: 1.106}
- polygon: [[1.481, 4.019], [-0.264, 5.513], [-0.286, 3.432]]
- rect: {min: [5.024, 4.351], max: [6.755, 5.538]}
- rect: {min: [11.302, 2.577], max: [12.806, 5.229]}
- rect: {min: [8.792, 4.093], max: [10.371, 6.944]}
- rect: {min: [4.248, 8.101], max: [5.349, 9.137]}
