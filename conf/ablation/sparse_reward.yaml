# @package _global_
# Ablation of improved_ddpg (conf/experiment/ablations.yaml): the sparse reward of Eq. 4 instead of the continuous one.
# algo.label only names the variant in reports; the one field that changes is the other line.
algo:
  label: Improved DDPG - sparse reward
env:
  reward: sparse
