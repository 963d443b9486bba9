# @package _global_
# Table 4: improved DDPG vs the original DDPG vs DQN on the paper's 20x20 map (9 runs).
# Run: python -m usv_torchrl.train -m +experiment=table4   (docs/experiments.md)
# Command-line overrides apply to every run (episodes=300) or narrow the sweep (seed=0).
hydra:
  sweep:
    dir: multirun/table4/${now:%Y-%m-%d_%H-%M-%S}
  job:
    config:
      override_dirname:
        # the experiment name is already in the sweep dir; each run's subdir names what varies
        exclude_keys: [experiment, resume, progress, threads]
  sweeper:
    params:
      algo: improved_ddpg,ddpg,dqn
      scenario: paper_20x20
      seed: 0,1,2
