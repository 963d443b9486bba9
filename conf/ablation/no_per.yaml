# @package _global_
# Ablation of improved_ddpg (conf/experiment/ablations.yaml): no prioritized replay (uniform, alpha = 0).
# algo.label only names the variant in reports; the one field that changes is the other line.
algo:
  label: Improved DDPG - no PER
  per:
    alpha: 0.0
