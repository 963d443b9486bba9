# @package _global_
# Improved DDPG vs the reconstructed CPER-MADDPG on the 15x15 and 20x20 maps (12 runs).
# Run: python -m usv_torchrl.train -m +experiment=cper   (docs/experiments.md)
# Command-line overrides apply to every run (episodes=300) or narrow the sweep (seed=0).
hydra:
  sweep:
    dir: multirun/cper/${now:%Y-%m-%d_%H-%M-%S}
  job:
    config:
      override_dirname:
        # the experiment name is already in the sweep dir; each run's subdir names what varies
        exclude_keys: [experiment, resume, progress, threads]
  sweeper:
    params:
      algo: improved_ddpg,cper_maddpg
      scenario: map_15x15_50,paper_20x20
      seed: 0,1,2
