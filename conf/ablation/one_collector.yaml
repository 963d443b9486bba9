# @package _global_
# Ablation of improved_ddpg (conf/experiment/ablations.yaml): one collector (start -> goal only, no bidirectional search).
# algo.label only names the variant in reports; the one field that changes is the other line.
algo:
  label: Improved DDPG - one collector
  collectors: 1
