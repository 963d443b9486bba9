# @package _global_
# Ablation of improved_ddpg (conf/experiment/ablations.yaml): the full method, nothing removed.
