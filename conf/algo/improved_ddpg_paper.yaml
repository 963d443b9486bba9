# The paper's parameter change (Section 4.2): exploration noise 0.2, tau 0.009.
defaults:
  - improved_ddpg
  - _self_
name: improved_ddpg_paper
label: Improved DDPG (noise 0.2, tau 0.009)
tau: 0.009
noise:
  scale: 0.2
