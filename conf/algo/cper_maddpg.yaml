# CPER-MADDPG (reconstructed): the multi-agent baseline (Liu et al.) that Hua et al. (2024)
# compare against. Its code is not available; usv_torchrl/algorithms/cper_maddpg.py is our
# reconstruction (docs/cper_maddpg.md). Two agents (forward boat, backward boat) with their own
# actors and centralized critics, combined prioritized replay over joint transitions.
# Networks, optimizer, replay alpha/beta and noise are improved_ddpg's (inherited), and so is the
# env (paper reward, 5 nearest obstacles: the schema defaults), so the comparison is fair.
defaults:
  - improved_ddpg
  - _self_
name: cper_maddpg
label: CPER-MADDPG (reconstructed)
family: cper_maddpg
collectors: 2
cper:
  td_weight: 1.0        # weight of |TD error| (mean of the two critics') in the priority
  reward_weight: 0.5    # weight of |reward| (mean of the two boats')
  recency_weight: 0.5   # weight of recency (1: newest transition, 0: oldest in the buffer)
  recent_fraction: 0.25 # share of each batch that is the newest transitions
