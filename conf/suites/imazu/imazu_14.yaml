# Imazu (1987) encounter case 14, as set up in TUD_RL (github.com/MarWaltz/TUD_RL,
# tud_rl/envs/_envs/Imazu.py; Sawada et al. 2021, JMST). Written by scripts/make_imazu.py.
# Target courses there (deg, clockwise from north, own ship 0): TS1 -10, TS2 -45, TS3 -90.
# Scaled: own ship east (+x) at 1 m/s, every ship at the meeting point [18.0, 18.0] after 15 s.
# The own ship's role at t = 0 (usv_torchrl/envs/colregs.py): TS1 crossing_give_way, TS2 crossing_give_way, TS3 crossing_give_way.
name: imazu_14
size: [41.0, 36.0]
start: [3.0, 18.0]
goal: [38.0, 18.0]
goal_radius: 0.5
safety_radius: 0.0
obstacles: []
vessels:
- {start: [3.228, 15.395], heading_deg: 10.0, speed: 1.0, radius: 0.5, behaviour: constant}
- {start: [7.393, 7.393], heading_deg: 45.0, speed: 1.0, radius: 0.5, behaviour: constant}
- {start: [18.0, 3.0], heading_deg: 90.0, speed: 1.0, radius: 0.5, behaviour: constant}
