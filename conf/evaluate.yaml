# python -m usv_torchrl.evaluate checkpoint=PATH [scenario_file=FILE]
# Held-out suite (writes suite/per_map.json, suite/aggregate.json, suite/contact_sheet.png):
#   python -m usv_torchrl.evaluate checkpoint=PATH|apf|path_follower|shortest_path scenario_dir=DIR
#   python -m usv_torchrl.evaluate checkpoint=PATH|apf|path_follower|shortest_path suite.n_maps=200 [suite.seed=2026]
defaults:
  - base_evaluate
  - _self_

# Generated held-out maps (suite.n_maps > 0 turns it on); random_scenarios arguments.
suite:
  n_maps: 0
  seed: 2026
  size: [20.0, 20.0]
  n_obstacles: [20, 40]
  kinds: [circle, rect, triangle]
  radius_range: [0.4, 1.5]

hydra:
  run:
    dir: outputs/eval/${now:%Y-%m-%d}/${now:%H-%M-%S}
  job:
    chdir: false
