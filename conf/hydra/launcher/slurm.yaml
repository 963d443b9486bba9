# Cluster launcher: every run of a sweep becomes one SLURM job (submitit).
#   pip install -e .[slurm]          # hydra-submitit-launcher (not installed by default)
#   python -m usv_torchrl.train -m +experiment=table4 hydra/launcher=slurm \
#       hydra.launcher.partition=cpu hydra.launcher.timeout_min=720
# Every field of submitit_slurm can be set here or on the command line; see
# https://hydra.cc/docs/plugins/submitit_launcher/
defaults:
  - submitit_slurm
  - _self_

# partition: cpu              # your cluster's partition
# timeout_min: 720            # wall-clock limit per run (minutes)
# cpus_per_task: 2            # the runs are CPU-bound; threads=<n> sets torch's threads
# mem_gb: 8
# nodes: 1
# tasks_per_node: 1
# gpus_per_node: 0
# array_parallelism: 32       # at most this many runs at once
# account: my_account
# qos: normal
# additional_parameters: {}   # e.g. {mail-type: END}
# submitit_folder: ${hydra.sweep.dir}/.submitit/%j
