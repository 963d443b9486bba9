# @package _global_
# Obstacle layouts: improved DDPG on the dense 20x20 map and the triangle map (6 runs).
# Run: python -m usv_torchrl.train -m +experiment=obstacles   (docs/experiments.md)
# Command-line overrides apply to every run (episodes=300) or narrow the sweep (seed=0).
hydra:
  sweep:
    dir: multirun/obstacles/${now:%Y-%m-%d_%H-%M-%S}
  job:
    config:
      override_dirname:
        # the experiment name is already in the sweep dir; each run's subdir names what varies
        exclude_keys: [experiment, resume, progress, threads]
  sweeper:
    params:
      algo: improved_ddpg
      scenario: paper_20x20_dense,paper_triangles
      seed: 0,1,2
