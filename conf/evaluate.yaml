# python -m usv_torchrl.evaluate checkpoint=PATH [scenario_file=FILE]
defaults:
  - base_evaluate
  - _self_

hydra:
  run:
    dir: outputs/eval/${now:%Y-%m-%d}/${now:%H-%M-%S}
  job:
    chdir: false
