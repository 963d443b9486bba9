# The paper's method: continuous reward, 5 nearest obstacles, prioritized replay,
# two collectors (start->goal and goal->start) into one buffer, noise variance ~ 1/step.
# Its values are the defaults of the DDPG family schema (DDPGAlgoConfig in
# usv_torchrl/algorithms/ddpg.py, shared fields in usv_torchrl/config.py), so this file only names
# that schema; the other presets state what they change. The paper's Table 3 is not in its text:
# these defaults are ours (see README).
defaults:
  - ddpg_config
  - _self_
