"""The prepared GPU check of issue 12, target 4: one short script for a lent CUDA machine.

    .venv/bin/python benchmarks/device_check.py                 # everything below, ~5 minutes
    .venv/bin/python benchmarks/device_check.py --skip-tests --skip-train
    .venv/bin/python benchmarks/device_check.py --device cpu --sizes 1024 --updates 20   # the script checked here

On a machine the ``device`` tool lends (docs: the tool's README; a few minutes of GPU time per task)
the time is short, so this does, in order, each part on its own (a part that fails prints its error
and the rest still runs), and prints markdown to paste into BENCHMARKS.md:

1. the card, torch, CUDA and torchrl versions;
2. ``tests/test_cuda.py`` and the env's CUDA-parametrized tests (``tests/test_env.py -k cuda``):
   env, collectors, buffer and updates of every algorithm family on the GPU, a GPU checkpoint on
   the CPU, resume, the evaluation CLI, the generalist;
3. env-steps/s of ``USVEnv`` on ``paper_20x20``, K = 5, random actions, at N = 8192 and 65536 boats:
   ``_step`` alone and ``env.rollout(T, break_when_any_done=False)`` (the issue's measure), on the
   GPU and, at 8192, on this machine's CPU (its cores, all threads) for the ratio;
4. milliseconds per gradient update of the default ``improved_ddpg`` (prioritized sample,
   ``DDPGLoss`` forward and backward, two Adam steps, soft update, priority write-back) from a
   buffer of 20,000 random-action transitions, on the GPU and on the CPU with one thread;
5. the default training run (``python -m usv_torchrl.train seed=0 device=cuda``): its wall-clock,
   frames, updates and whether its forward boat arrived alone (the learning must not depend on the
   device beyond float rounding).

Every GPU timing synchronizes the device before reading the clock.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def _rate(run, per_call: int, device: str, repeats: int = 3, calls: int = 20) -> float:
    """Best of ``repeats`` rates (units/s) of ``calls`` calls of ``run`` after one warm-up call."""
    run()
    _sync(device)
    rates = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(calls):
            run()
        _sync(device)
        rates.append(calls * per_call / (time.perf_counter() - t))
    return max(rates)


def header() -> None:
    import torchrl

    print(f"## Device check ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())})\n")
    card = torch.cuda.get_device_name(0) if torch.cuda.is_available() else "no CUDA device"
    print(f"- card: {card}; CUDA {torch.version.cuda}; torch {torch.__version__}; torchrl {torchrl.__version__}")
    print(f"- host: {platform.processor() or platform.machine()}, {torch.get_num_threads()} torch threads\n")


def tests(device: str) -> None:
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_cuda.py",
           *(["tests/test_env.py", "-k", "cuda"] if device == "cuda" else [])]
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=420,
                          env=os.environ | {"CI": "true", "USV_TEST_DEVICE": device})
    lines = proc.stdout.strip().splitlines()
    print(f"### Tests on the GPU\n\n`{' '.join(cmd[2:])}`: exit {proc.returncode}, {lines[-1] if lines else ''}\n")
    if proc.returncode:
        print("```\n" + "\n".join(lines[-60:]) + "\n```\n")


def env_rates(device: str, sizes: list[int], steps: int) -> None:
    from tensordict import TensorDict

    from usv_torchrl.envs import USVEnv
    from usv_torchrl.resources import conf_dir
    from usv_torchrl.scenario import Scenario

    scenario = Scenario.from_yaml(conf_dir() / "scenario" / "paper_20x20.yaml")
    print("### Env-steps/s, `paper_20x20`, K = 5, random actions\n")
    print("| device | N | `_step` | `rollout(T)` |")
    print("|---|---:|---:|---:|")
    rows = [(device, n) for n in sizes] + ([("cpu", sizes[0])] if device != "cpu" else [])
    for device, n in rows:
        env = USVEnv(scenario, batch_size=[n], k_nearest=5, device=device)
        env.set_seed(0)
        env.reset()

        def step(env=env, n=n, device=device):
            env._step(TensorDict({"action": torch.rand(n, 2, device=device) * 2 - 1}, batch_size=[n]))

        step_rate = _rate(step, n, device)
        rollout_rate = _rate(lambda env=env: env.rollout(steps, break_when_any_done=False), n * steps, device,
                             repeats=3, calls=1)
        print(f"| {device} | {n} | {step_rate:,.0f} | {rollout_rate:,.0f} |")
    print()


def update_ms(device: str, updates: int) -> None:
    from train_throughput import _our_algorithm

    print("### Milliseconds per gradient update (default `improved_ddpg`, batch 256, 128 x 128)\n")
    print("| device | torch threads | ms per update |")
    print("|---|---:|---:|")
    threads = torch.get_num_threads()
    for device in dict.fromkeys([device, "cpu"]):
        if device == "cpu":
            torch.set_num_threads(1)
        algorithm = _our_algorithm(f"device={device}")
        rate = _rate(lambda: algorithm.update(0.5), 1, device, repeats=3, calls=updates)
        print(f"| {device} | {torch.get_num_threads()} | {1e3 / rate:.3f} |")
        torch.set_num_threads(threads)
    print()


def train_run(device: str, seed: int) -> None:
    run_dir = Path(tempfile.mkdtemp(prefix="device_check_"))
    cmd = [sys.executable, "-m", "usv_torchrl.train", f"seed={seed}", f"device={device}", "progress=false",
           f"run_dir={run_dir}"]
    t = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=420)
    seconds = time.perf_counter() - t
    print(f"### The default run on `{device}`\n\n`{' '.join(cmd[2:-1])}`: exit {proc.returncode}, {seconds:.0f} s "
          "with start-up\n")
    if proc.returncode:
        print("```\n" + proc.stderr[-3000:] + "\n```\n")
        return
    final = json.loads((run_dir / "eval.json").read_text())
    print(f"- wall_time {final['wall_time']} s, {final['frames']} frames, {final['updates']} updates; forward "
          f"boat {final.get('forward_outcome')}, forward path / shortest {final.get('forward_path_ratio')}, "
          f"plan {final.get('mode')} {final.get('path_ratio')}\n")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda", help="the device checked (cpu: to check this script)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[8192, 65536])
    parser.add_argument("--steps", type=int, default=50, help="T of each timed rollout")
    parser.add_argument("--updates", type=int, default=200, help="updates per timed round")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--skip-tests", action="store_true")
    parser.add_argument("--skip-train", action="store_true")
    args = parser.parse_args()
    torch.manual_seed(0)
    d = args.device
    parts = [header, *([] if args.skip_tests else [lambda: tests(d)]), lambda: env_rates(d, args.sizes, args.steps),
             lambda: update_ms(d, args.updates), *([] if args.skip_train else [lambda: train_run(d, args.seed)])]
    failed = 0
    for part in parts:
        try:
            part()
        except Exception:  # each part on its own: the GPU minutes are few
            failed += 1
            print("```\n" + traceback.format_exc()[-3000:] + "```\n")
        sys.stdout.flush()
    print(f"{failed} part(s) failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
