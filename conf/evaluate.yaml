# python -m usv_torchrl.evaluate checkpoint=PATH [scenario_file=FILE]
# Held-out suites (write suite/per_map.json, suite/aggregate.json, suite/contact_sheet.png):
#   python -m usv_torchrl.evaluate checkpoint=PATH|apf|apf_route|path_follower|shortest_path scenario_dir=DIR
#   python -m usv_torchrl.evaluate checkpoint=... suite.n_maps=200 [suite.seed=2026]   # generated static maps
#   python -m usv_torchrl.evaluate checkpoint=... suite=imazu|traffic|currents          # named suites
# A suite is a config group, conf/suite/<name>.yaml: `generated` (the default, off until
# suite.n_maps > 0), `imazu` (shipped files, conf/suites/imazu/), `traffic` and `currents`
# (generated from fixed seeds); docs/metrics.md, "Named suites".
defaults:
  - base_evaluate
  - suite: generated
  - _self_

hydra:
  run:
    dir: outputs/eval/${now:%Y-%m-%d}/${now:%H-%M-%S}
  job:
    chdir: false
