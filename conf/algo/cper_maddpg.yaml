# CPER-MADDPG (reconstructed): the multi-agent baseline (Liu et al.) that Hua et al. (2024)
# compare against. Its code is not available; usv_torchrl/algorithms/cper_maddpg.py is our
# reconstruction (docs/cper_maddpg.md). Two agents (forward boat, backward boat) with their own
# actors and centralized critics, combined prioritized replay over joint transitions.
# Every value is a default of its schema (CPERAlgoConfig in usv_torchrl/algorithms/cper_maddpg.py):
# the CPER weights there, and networks, optimizer, replay alpha/beta and noise shared with
# improved_ddpg's schema; the env is improved_ddpg's too (paper reward, 5 nearest obstacles), so
# the comparison is fair.
defaults:
  - cper_maddpg_config
  - _self_
