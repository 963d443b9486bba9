# @package _global_
# Ablation of improved_ddpg (conf/experiment/ablations.yaml): no region restriction (every obstacle in the observation).
# algo.label only names the variant in reports; the one field that changes is the other line.
algo:
  label: Improved DDPG - no region restriction
env:
  k_nearest: null
