# @package suite
# The 22 Imazu (1987) encounter cases, 1-3 target ships on constant courses, in open water, in
# the geometry of TUD_RL's tud_rl/envs/_envs/Imazu.py scaled to this boat (scripts/make_imazu.py
# writes conf/suites/imazu/*.yaml; docs/metrics.md, "Named suites"):
#   python -m usv_torchrl.evaluate checkpoint=apf_route suite=imazu
# A shipped suite needs only these two keys: the maps are every *.yaml of conf/<files>.
name: imazu
files: suites/imazu
