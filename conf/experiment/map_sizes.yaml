# @package _global_
# Map sizes: improved DDPG on the 25x25 (80 obstacles) and 15x15 (50 obstacles) maps (6 runs).
# Run: python -m usv_torchrl.train -m +experiment=map_sizes   (docs/experiments.md)
# Command-line overrides apply to every run (episodes=300) or narrow the sweep (seed=0).
hydra:
  sweep:
    dir: multirun/map_sizes/${now:%Y-%m-%d_%H-%M-%S}
  job:
    config:
      override_dirname:
        # the experiment name is already in the sweep dir; each run's subdir names what varies
        exclude_keys: [experiment, resume, progress, threads]
  sweeper:
    params:
      algo: improved_ddpg
      scenario: map_25x25_80,map_15x15_50
      seed: 0,1,2
