# @package _global_
# Ablation of improved_ddpg (conf/experiment/ablations.yaml): constant exploration noise instead of the 1/step schedule.
# algo.label only names the variant in reports; the one field that changes is the other line.
algo:
  label: Improved DDPG - constant noise
  noise:
    schedule: constant
