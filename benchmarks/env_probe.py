"""The environment configurations of ``env_throughput.py`` and one rollout measurement of them.

Run as a script it measures ``USVEnv`` from another source tree (``--root``, e.g. an extracted
older commit), so that ``env_throughput.py --compare REV`` can interleave the old code with the
current one on the same machine in the same minutes:

    .venv/bin/python benchmarks/env_probe.py --root /tmp/old --config paper_k5 --n 8192 --steps 60

prints one JSON line (env-steps/s: best and median wall-clock, best per CPU-second). Nothing here
imports ``usv_torchrl`` at module level, so the tree on ``sys.path`` first decides which code runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time

#: The configurations measured side by side (``--compare``). ``paper_k5``: the target (issue 12);
#: ``traffic``: 8 vessels and a current, their observation (issue 13); ``generalist``: the
#: route-guided generalist's env (conf/experiment/generalist.yaml with the training defaults of
#: EnvConfig) on a pool of generated maps.
CONFIGS = ("paper_k5", "traffic", "generalist")
TRAFFIC_OPTIONS = {"k_nearest": 5, "k_vessels": 3, "observe_current": True}
GENERALIST_OPTIONS = {
    "map_sampling": "per_reset", "guidance": "route", "guidance_lookahead": 1.5, "guidance_margin": 0.4,
    "k_nearest": 8, "collision_penalty": -25.0, "goal_reward": 25.0, "heading_weight": 5.0, "step_cost": -0.1,
    "min_speed": 0.2, "max_steps": 150,
}
#: Maps in the generalist's pool here (training uses 2000; planning their routes takes ~20 ms each,
#: and the per-step cost does not depend on the pool's size).
GENERALIST_MAPS = 200


def with_traffic(scenario):
    """``scenario`` with 8 seeded vessels and a current (a drift and two vortices, <= 0.4 m/s)."""
    from usv_torchrl.scenario import Current, Vortex, random_traffic

    w, h = scenario.size
    current = Current((0.05, 0.0), (Vortex((0.3 * w, 0.6 * h), 1.5, 1.5), Vortex((0.7 * w, 0.3 * h), -1.5, 1.5)))
    return random_traffic(dataclasses.replace(scenario, current=current), seed=0, n_vessels=8)


def generalist_maps(n_maps: int = GENERALIST_MAPS) -> list:
    """The generalist's generated pool (conf/scenario/random.yaml, ``n_maps`` of them)."""
    import yaml

    from usv_torchrl.resources import conf_dir
    from usv_torchrl.training.map_pool import generator_config, map_pool

    cfg = yaml.safe_load((conf_dir() / "scenario" / "random.yaml").read_text())
    cfg["generator"]["n_maps"] = n_maps
    return map_pool(generator_config(cfg))


def make_env(config: str, n: int, scenario: str = "paper_20x20", **extra):
    """The ``USVEnv`` of configuration ``config`` (one of ``CONFIGS``) with ``n`` boats."""
    from usv_torchrl.envs import USVEnv
    from usv_torchrl.resources import conf_dir
    from usv_torchrl.scenario import Scenario

    if config == "generalist":
        return USVEnv(generalist_maps(), batch_size=[n], **GENERALIST_OPTIONS, **extra)
    sc = Scenario.from_yaml(conf_dir() / "scenario" / f"{scenario}.yaml")
    if config == "paper_k5":
        return USVEnv(sc, batch_size=[n], k_nearest=5, **extra)
    if config == "traffic":
        return USVEnv(with_traffic(sc), batch_size=[n], **TRAFFIC_OPTIONS, **extra)
    raise ValueError(f"config must be one of {CONFIGS}, got {config!r}")


def measure_rollout(env, steps: int, repeats: int, warm_up: bool = True) -> dict[str, float]:
    """``env.rollout(steps, break_when_any_done=False)`` with random actions (after a seeded warm-up
    unless ``warm_up=False``: the caller has run the env already): env-steps/s, best and median
    wall-clock and best per CPU-second (``time.process_time``; on a shared machine it counts only
    this process's time, so it moves less with the load). ``env_throughput.py`` times with it too."""
    import torch

    n = env.batch_size[0]
    if warm_up:
        env.set_seed(0)
        torch.manual_seed(0)
        env.rollout(5, break_when_any_done=False)
    wall, cpu = [], []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        env.rollout(steps, break_when_any_done=False)
        wall.append(n * steps / (time.perf_counter() - t0))
        cpu.append(n * steps / (time.process_time() - c0))
    return {"best": max(wall), "median": statistics.median(wall), "cpu_best": max(cpu)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", required=True, help="source tree whose usv_torchrl is measured")
    ap.add_argument("--config", choices=CONFIGS, required=True)
    ap.add_argument("--n", type=int, default=8192)
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    sys.path.insert(0, args.root)
    import torch

    torch.set_num_threads(args.threads)
    env = make_env(args.config, args.n)
    print(json.dumps(measure_rollout(env, args.steps, args.repeats)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
