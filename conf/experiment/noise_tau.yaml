# @package _global_
# Section 4.2: our improved DDPG defaults vs the paper's noise 0.2 / tau 0.009 (6 runs).
# Run: python -m usv_torchrl.train -m +experiment=noise_tau   (docs/experiments.md)
# Command-line overrides apply to every run (episodes=300) or narrow the sweep (seed=0).
hydra:
  sweep:
    dir: multirun/noise_tau/${now:%Y-%m-%d_%H-%M-%S}
  job:
    config:
      override_dirname:
        # the experiment name is already in the sweep dir; each run's subdir names what varies
        exclude_keys: [experiment, resume, progress, threads]
  sweeper:
    params:
      algo: improved_ddpg,improved_ddpg_paper
      scenario: paper_20x20
      seed: 0,1,2
