# TD3 (Fujimoto et al. 2018: twin critics with the minimum in the target, target policy smoothing,
# delayed actor updates; TorchRL's TD3Loss) in place of DDPG, with everything else of the
# improved DDPG (reward, 5 nearest obstacles, PER, two collectors, noise, n-step targets): the
# stronger modern learner the paper's method is compared with. Options: algo.td3.*.
defaults:
  - improved_ddpg
  - _self_
name: td3
label: TD3
family: td3
imitation:
  enabled: false  # TD3 takes the demonstrations alone (labels and the cloning term are DDPG's)
