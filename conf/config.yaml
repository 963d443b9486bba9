# Default experiment: the paper's improved DDPG on its 20x20 map.
# Every key is validated against the dataclass schema in usv_torchrl/config.py.
defaults:
  - base_config
  - scenario: paper_20x20
  - algo: improved_ddpg
  - _self_

seed: 0
# A budget of experience, not of episodes: on dense maps most early episodes end in a hit after
# 10-20 steps, and 600 episodes there were 7,400-14,000 frames (RESULTS.md "A learner that drives").
frames: 16000
episodes: 100000  # the frame budget ends the run
threads: 1
env:
  # The reward's potential shaping discounts as the learner does (Ng et al. 1999: shaping with
  # the learner's gamma keeps the optimal policy); set env.shaping_gamma to decouple them.
  shaping_gamma: ${algo.gamma}

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${algo.name}_${scenario.name}_s${seed}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [resume, progress, threads]
