# @package _global_
# Ablations: the full improved DDPG and five variants with one component removed each
# (conf/ablation/*.yaml, one override each plus its algo.label), on paper_20x20 (18 runs).
# Run: python -m usv_torchrl.train -m +experiment=ablations   (docs/experiments.md)
# Command-line overrides apply to every run (episodes=300) or narrow the sweep (seed=0).
hydra:
  sweep:
    dir: multirun/ablations/${now:%Y-%m-%d_%H-%M-%S}
  job:
    config:
      override_dirname:
        # the experiment name is already in the sweep dir; each run's subdir names what varies
        exclude_keys: [experiment, resume, progress, threads]
  sweeper:
    params:
      algo: improved_ddpg
      scenario: paper_20x20
      +ablation: full,no_per,no_region,one_collector,sparse_reward,constant_noise
      seed: 0,1,2
