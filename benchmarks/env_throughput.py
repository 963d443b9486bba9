"""Environment throughput: env-steps per second of ``USVEnv`` and of the gymnasium view.

    .venv/bin/python benchmarks/env_throughput.py            # full run (~3-5 min on 2 cores)
    .venv/bin/python benchmarks/env_throughput.py --quick    # short run (~30 s)
    .venv/bin/python benchmarks/env_throughput.py --profile  # + where the time goes at N = 8192
    .venv/bin/python benchmarks/env_throughput.py --traffic --profile  # + the same with the vessels
    .venv/bin/python benchmarks/env_throughput.py --threads 2 1  # one set of tables per thread count
    .venv/bin/python benchmarks/env_throughput.py --traffic  # + 8 vessels and a current per map (issue #13)
    .venv/bin/python benchmarks/env_throughput.py --generalist  # + the route-guided generalist's env (K=8)
    .venv/bin/python benchmarks/env_throughput.py --floor  # + a zero-cost env through the same rollout
    .venv/bin/python benchmarks/env_throughput.py --compare 41ecf65  # + that commit and this tree, interleaved

Measured, for each scenario, boat count ``N`` and observation size ``K`` (5 nearest or all):

- ``_step``: a loop over ``env._step(td)`` with fresh random actions, no resets (the simulator
  alone, without TensorDict/EnvBase bookkeeping);
- ``rollout``: ``env.rollout(T, break_when_any_done=False)`` with random actions (what a
  collector pays: spec checks, ``step_mdp``, auto-resets, stacking of the trajectory);
- ``gym``: ``USVGymEnv.step`` on one boat, reset on done.

With ``--traffic`` each scenario also runs (K = 5 only) with 8 seeded vessels
(``random_traffic``, every encounter kind), a current (uniform drift + 2 Rankine vortices) and
the observation of both (``k_vessels=3``, ``observe_current``); the target there (issue #13) is
``_step`` at N = 8192 >= 500,000/s. ``--generalist`` adds the route-guided generalist's env
(``env_probe.GENERALIST_OPTIONS``: per-reset generated maps, route guidance, K = 8) on a pool of
``env_probe.GENERALIST_MAPS`` generated maps.

``--floor`` runs a stand-in whose ``_step`` only clones a stored output (no dones, so no resets)
through the same ``rollout``: what TorchRL's loop, ``step_mdp`` and the final stacking cost on
their own, the ceiling for any environment with these output keys. ``--compare REV`` extracts
commit ``REV`` (``git archive``) and measures it and this tree alternately, each run a fresh
process (``env_probe.py``), at the largest N, for the paper map (K = 5) and, with ``--traffic`` /
``--generalist``, those configurations: before/after on the same machine in the same minutes.

Beside each wall-clock figure the table gives env-steps per CPU-second of the process
(``time.process_time``): on a machine shared with other jobs it moves far less with their load.

Each figure is env-steps/s (boat-steps: ``N x T / seconds``), the best of ``--repeats`` runs of
about ``--seconds`` each after a warm-up; the median is shown beside it. The script prints
markdown.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from env_probe import GENERALIST_MAPS, TRAFFIC_OPTIONS, make_env, measure_rollout, with_traffic  # noqa: E402
from tensordict import TensorDict  # noqa: E402

from usv_torchrl.envs import USVEnv, USVGymEnv  # noqa: E402
from usv_torchrl.envs.gym_env import resolve_scenario  # noqa: E402

TARGET_ROLLOUT_8192 = 2_000_000
TARGET_RATIO = 300
TARGET_TRAFFIC_STEP_8192 = 500_000
#: A rollout's stacked output is kept under this many bytes (T is cut to fit): the output of
#: N = 8192 boats is ~0.5 kB per boat-step, so an uncapped T of 5000 would need ~20 GB.
ROLLOUT_BYTES = 1.5e9


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def load_average() -> str:
    try:
        return " / ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def timed(run_steps, steps_per_call: int, seconds: float, repeats: int, min_calls: int = 3) -> tuple[float, float]:
    """Best and median steps/s of ``run_steps(calls)``, ``calls`` chosen so one run takes ``seconds``."""
    run_steps(2)  # warm-up
    t0 = time.perf_counter()
    run_steps(3)
    per_call = max((time.perf_counter() - t0) / 3, 1e-7)
    calls = max(min_calls, int(seconds / per_call))
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run_steps(calls)
        rates.append(calls * steps_per_call / (time.perf_counter() - t0))
    return max(rates), statistics.median(rates)


def bench_step(env: USVEnv, seconds: float, repeats: int) -> tuple[float, float]:
    n = env.batch_size[0]
    env.reset()

    def run(calls):
        for _ in range(calls):
            a = torch.rand(n, 2) * 2 - 1
            env._step(TensorDict({"action": a}, batch_size=env.batch_size))

    return timed(run, n, seconds, repeats)


def bench_rollout(env: USVEnv, seconds: float, repeats: int) -> tuple[float, float, float]:
    """Best and median wall-clock env-steps/s of ``env.rollout(T)``, and the best per CPU-second."""
    env.reset()
    # T steps per rollout call: calibrate on a short rollout so one call takes ~seconds.
    env.rollout(5, break_when_any_done=False)
    t0 = time.perf_counter()
    td = env.rollout(10, break_when_any_done=False)
    per_step = (time.perf_counter() - t0) / 10
    per_step_bytes = td.bytes() / 10
    del td
    t = int(min(max(seconds / per_step, 10), 5000, max(ROLLOUT_BYTES / per_step_bytes, 10)))
    rates = measure_rollout(env, t, repeats, warm_up=False)
    return rates["best"], rates["median"], rates["cpu_best"]


class _FloorEnv(USVEnv):
    """``USVEnv``'s specs and output keys, with a ``_step`` that only clones a stored output."""

    def _step(self, tensordict):
        return self._floor_output.clone()


def bench_floor(scenario, n: int, seconds: float, repeats: int) -> tuple[float, float, float]:
    env = _FloorEnv(scenario, batch_size=[n])
    env._floor_output = USVEnv._step(env, env.rand_action(env.reset()))
    env._floor_output["done"].zero_(), env._floor_output["terminated"].zero_(), env._floor_output["truncated"].zero_()
    return bench_rollout(env, seconds, repeats)


def bench_gym(scenario, k, seconds: float, repeats: int) -> tuple[float, float]:
    env = USVGymEnv(scenario, k_nearest=k)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(4096, 2)).astype(np.float32)
    i = 0

    def run(calls):
        nonlocal i
        for _ in range(calls):
            _, _, term, trunc, _ = env.step(actions[i % 4096])
            i += 1
            if term or trunc:
                env.reset()

    return timed(run, 1, seconds, repeats, min_calls=50)


def fmt(x: float) -> str:
    return f"{x:,.0f}"


def profile_rollout(scenario_name: str, n: int, steps: int, traffic: bool = False) -> None:
    """Top ops (torch.profiler) and top Python functions (cProfile) of a rollout at ``N = n``; with
    ``traffic`` on the scenario with 8 vessels and a current (``--traffic``'s rows)."""
    import cProfile
    import io
    import pstats

    from torch.profiler import ProfilerActivity, profile

    if traffic:
        env = USVEnv(with_traffic(resolve_scenario(scenario_name)), batch_size=[n], **TRAFFIC_OPTIONS)
        label = f"{scenario_name} + 8 vessels and a current, N={n}, K=5, 3 vessel slots"
    else:
        env = USVEnv(resolve_scenario(scenario_name), batch_size=[n])
        label = f"{scenario_name}, N={n}, K=5"
    env.rollout(5, break_when_any_done=False)
    t0 = time.perf_counter()
    env.rollout(steps, break_when_any_done=False)
    wall = time.perf_counter() - t0
    print(f"\n#### Profile ({torch.get_num_threads()} thread(s)): rollout({steps}) on {label} "
          f"({fmt(n * steps / wall)} env-steps/s unprofiled, {wall * 1e3 / steps:.2f} ms per step)\n")

    with profile(activities=[ProfilerActivity.CPU]) as prof:
        env.rollout(steps, break_when_any_done=False)
    events = prof.key_averages()
    total = sum(e.self_cpu_time_total for e in events)
    rows = sorted(events, key=lambda e: e.self_cpu_time_total, reverse=True)[:15]
    print("torch.profiler, top ops by self CPU time:\n")
    print("| op | calls | self CPU ms / step | share |")
    print("|---|---:|---:|---:|")
    for e in rows:
        print(f"| `{e.key}` | {e.count // steps}/step | {e.self_cpu_time_total / 1e3 / steps:.3f} | "
              f"{100 * e.self_cpu_time_total / total:.1f}% |")

    pr = cProfile.Profile()
    pr.enable()
    env.rollout(steps, break_when_any_done=False)
    pr.disable()
    st = pstats.Stats(pr)
    tot = st.total_tt
    print("\ncProfile, cumulative time of the main functions (share of the rollout):\n")
    print("| function | cumulative ms / step | share |")
    print("|---|---:|---:|")
    wanted = [
        ("common.py", "rollout"), ("common.py", "_step_and_maybe_reset"), ("common.py", "step"),
        ("usv_env.py", "_step"), ("usv_env.py", "_observe"), ("geometry.py", "signed_distance"),
        ("geometry.py", "nearest_offsets"), ("geometry.py", "swept_hits"), ("kinematics.py", "integrate"),
        ("rewards.py", "reward_terms"), ("usv_env.py", "_output"), ("usv_env.py", "_goal_entry"),
        ("common.py", "maybe_reset"), ("usv_env.py", "maybe_reset"), ("usv_env.py", "_reset_rows"),
        ("usv_env.py", "_reset"), ("utils.py", "_update_during_reset"), ("geometry.py", "nearest_offsets_xy"),
        ("common.py", "_step_proc_data"), ("utils.py", "step_mdp"), ("_td.py", "__init__"),
        ("common.py", "rand_action"), ("_torch_func.py", "_stack"),
        # the vessels and the current (with traffic)
        ("vessels.py", "advance"), ("vessels.py", "swept_vessel_hits"), ("usv_env.py", "_vessel_block"),
        ("vessels.py", "closest_approach"), ("usv_env.py", "_traffic_output"), ("usv_env.py", "_vessel_clearance"),
        ("currents.py", "velocity"), ("usv_env.py", "_reset_vessels"),
    ]
    stats = st.stats  # {(file, line, name): (cc, nc, tt, ct, callers)}
    for fname, func in wanted:
        ct = sum(v[3] for (f, _, name), v in stats.items() if f.endswith(fname) and name == func)
        if ct:
            print(f"| `{fname}:{func}` | {ct * 1e3 / steps:.3f} | {100 * ct / tot:.1f}% |")
    buf = io.StringIO()
    pstats.Stats(pr, stream=buf).sort_stats("tottime").print_stats(12)
    print("\ncProfile, top functions by own time:\n\n```")
    print("\n".join(buf.getvalue().strip().splitlines()[-16:]))
    print("```")


def run_tables(args, seconds: float, repeats: int, threads: int) -> None:
    torch.set_num_threads(threads)
    print(f"### torch threads: {torch.get_num_threads()}\n")
    print(f"- load average (1/5/15 min) at start: {load_average()}\n")
    ks = [("5", 5), ("all", None)]
    results: dict[tuple, tuple[float, float]] = {}
    small = min(args.sizes)
    print("| scenario | K | N | `_step` | rollout | rollout per CPU-s | rollout / N=1 |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for name in args.scenarios:
        sc = resolve_scenario(name)
        for k_label, k in ks:
            for n in args.sizes:
                env = USVEnv(sc, batch_size=[n], k_nearest=k)
                env.set_seed(0)
                torch.manual_seed(0)
                s = bench_step(env, seconds, repeats)
                r = bench_rollout(env, seconds, repeats)
                results[(name, k_label, n, "step")] = s
                results[(name, k_label, n, "rollout")] = r
                base = results.get((name, k_label, small, "rollout"))
                ratio = f"{r[0] / base[0]:,.0f}x" if base else ""
                print(f"| {name} ({sc.n_obstacles} obst.) | {k_label} | {n} | {fmt(s[0])} ({fmt(s[1])}) | "
                      f"{fmt(r[0])} ({fmt(r[1])}) | {fmt(r[2])} | {ratio} |", flush=True)
                del env
        if args.traffic:
            traffic = with_traffic(sc)
            for n in args.sizes:
                env = USVEnv(traffic, batch_size=[n], **TRAFFIC_OPTIONS)
                env.set_seed(0)
                torch.manual_seed(0)
                s = bench_step(env, seconds, repeats)
                r = bench_rollout(env, seconds, repeats)
                results[(name, "traffic", n, "step")] = s
                print(f"| {name} + 8 vessels, current | 5, 3 vessels | {n} | {fmt(s[0])} ({fmt(s[1])}) | "
                      f"{fmt(r[0])} ({fmt(r[1])}) | {fmt(r[2])} | |", flush=True)
                del env
    if args.generalist:
        for n in args.sizes:
            env = make_env("generalist", n)
            s = bench_step(env, seconds, repeats)
            r = bench_rollout(env, seconds, repeats)
            print(f"| generalist: {GENERALIST_MAPS} generated maps, route-guided | 8 | {n} | "
                  f"{fmt(s[0])} ({fmt(s[1])}) | {fmt(r[0])} ({fmt(r[1])}) | {fmt(r[2])} | |", flush=True)
            del env
    if args.floor:
        n = max(args.sizes)
        r = bench_floor(resolve_scenario(args.scenarios[0]), n, seconds, repeats)
        print(f"| zero-cost stand-in, {args.scenarios[0]} output keys (TorchRL's share) | 5 | {n} | | "
              f"{fmt(r[0])} ({fmt(r[1])}) | {fmt(r[2])} | |", flush=True)

    print("\n| scenario | K | gymnasium `step`, 1 boat (reset on done) |")
    print("|---|---|---:|")
    for name in args.scenarios:
        for k_label, k in ks:
            g = bench_gym(name, k, seconds, repeats)
            print(f"| {name} | {k_label} | {fmt(g[0])} ({fmt(g[1])}) |", flush=True)

    big = max(args.sizes)
    print(f"\nRatio N={big} / N={small} (rollout, best figures):\n")
    for name in args.scenarios:
        for k_label, _ in ks:
            r = results[(name, k_label, big, "rollout")][0] / results[(name, k_label, small, "rollout")][0]
            print(f"- {name}, K={k_label}: {r:,.0f}x")
    first = args.scenarios[0]
    if (first, "5", 8192, "rollout") in results:
        r8k = results[(first, "5", 8192, "rollout")][0]
        ratio = r8k / results[(first, "5", small, "rollout")][0]
        print(f"\nTargets ({first}, K=5, {threads} thread(s)): rollout at N=8192 >= {fmt(TARGET_ROLLOUT_8192)}/s: "
              f"{'met' if r8k >= TARGET_ROLLOUT_8192 else 'MISSED'} ({fmt(r8k)}); "
              f"N=8192 / N={small} >= {TARGET_RATIO}x: {'met' if ratio >= TARGET_RATIO else 'MISSED'} ({ratio:,.0f}x)")
    if (first, "traffic", 8192, "step") in results:
        s8k = results[(first, "traffic", 8192, "step")][0]
        print(f"\nTarget ({first} + 8 vessels and a current, {threads} thread(s)): `_step` at N=8192 >= "
              f"{fmt(TARGET_TRAFFIC_STEP_8192)}/s: {'met' if s8k >= TARGET_TRAFFIC_STEP_8192 else 'MISSED'} "
              f"({fmt(s8k)})")
    print(f"\nLoad average at the end: {load_average()}\n")
    if args.compare:
        compare(args, max(args.sizes), threads)
    if args.profile:
        profile_rollout(first, big, steps=10 if args.quick else 30)
        if args.traffic:
            profile_rollout(first, big, steps=10 if args.quick else 30, traffic=True)
        print()


def compare(args, n: int, threads: int) -> None:
    """Commit ``args.compare`` and this tree, alternately, each run a fresh ``env_probe.py`` process."""
    here = Path(__file__).resolve().parents[1]
    configs = ["paper_k5"] + ["traffic"] * args.traffic + ["generalist"] * args.generalist
    steps = args.compare_steps
    with tempfile.TemporaryDirectory(prefix="env_compare_") as old:
        archive = subprocess.run(["git", "-C", str(here), "archive", args.compare], check=True, capture_output=True)
        subprocess.run(["tar", "-x", "-C", old], input=archive.stdout, check=True)
        rev = subprocess.run(["git", "-C", str(here), "rev-parse", "--short", args.compare], check=True,
                             capture_output=True, text=True).stdout.strip()
        print(f"\n#### {rev} vs this tree, interleaved (N={n}, rollout({steps}), {threads} thread(s), "
              f"{args.compare_rounds} rounds of one fresh process each)\n")
        print(f"- load average at start: {load_average()}\n")
        print(f"| configuration | {rev}: best (median) | {rev}: per CPU-s | this tree: best (median) | "
              f"this tree: per CPU-s | speed-up (wall, CPU) |")
        print("|---|---:|---:|---:|---:|---:|")
        for config in configs:
            runs: dict[str, list[dict]] = {"old": [], "new": []}
            for i in range(args.compare_rounds):
                for which in (("old", "new") if i % 2 == 0 else ("new", "old")):
                    root = old if which == "old" else str(here)
                    cmd = [sys.executable, str(here / "benchmarks" / "env_probe.py"), "--root", root,
                           "--config", config, "--n", str(n), "--steps", str(steps), "--threads", str(threads)]
                    out = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=root).stdout
                    runs[which].append(json.loads(out.strip().splitlines()[-1]))
            o, w = runs["old"], runs["new"]
            ob, nb = max(r["best"] for r in o), max(r["best"] for r in w)
            oc, nc = max(r["cpu_best"] for r in o), max(r["cpu_best"] for r in w)
            om, nm = statistics.median(r["best"] for r in o), statistics.median(r["best"] for r in w)
            print(f"| {config} | {fmt(ob)} ({fmt(om)}) | {fmt(oc)} | {fmt(nb)} ({fmt(nm)}) | {fmt(nc)} | "
                  f"{nb / ob:.2f}x, {nc / oc:.2f}x |", flush=True)
        print(f"\n- load average at the end: {load_average()}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="short run: one run of ~0.3 s per figure")
    ap.add_argument("--threads", type=int, nargs="+", default=[2],
                    help="torch thread counts to measure, one set of tables each (default 2)")
    ap.add_argument("--seconds", type=float, default=None, help="target seconds per measurement (default 1.5)")
    ap.add_argument("--repeats", type=int, default=None, help="measurements per figure (default 3)")
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 8192])
    ap.add_argument("--scenarios", nargs="+", default=["paper_20x20", "map_25x25_80"])
    ap.add_argument("--traffic", action="store_true",
                    help="also measure each scenario with 8 vessels and a current (K=5, k_vessels=3, flow sensor)")
    ap.add_argument("--generalist", action="store_true",
                    help="also measure the route-guided generalist's env (generated maps, K=8)")
    ap.add_argument("--floor", action="store_true",
                    help="also run a zero-cost stand-in env through the same rollout (TorchRL's share)")
    ap.add_argument("--compare", metavar="REV", default=None,
                    help="also measure commit REV and this tree alternately at the largest N")
    ap.add_argument("--compare-rounds", type=int, default=3, help="alternations of --compare (default 3)")
    ap.add_argument("--compare-steps", type=int, default=60, help="rollout length of --compare (default 60)")
    ap.add_argument("--profile", action="store_true",
                    help="also profile rollout at the largest N on the first scenario (and with --traffic "
                         "on it with the vessels and the current)")
    args = ap.parse_args(argv)
    seconds = args.seconds if args.seconds is not None else (0.3 if args.quick else 1.5)
    repeats = args.repeats if args.repeats is not None else (1 if args.quick else 3)

    import tensordict
    import torchrl

    print("## Environment throughput\n")
    knobs = ("OMP_WAIT_POLICY", "OMP_NUM_THREADS", "THP_MEM_ALLOC_ENABLE", "MALLOC_MMAP_THRESHOLD_",
             "MALLOC_TRIM_THRESHOLD_", "MALLOC_TOP_PAD_")
    env_vars = "".join(f"{k}={os.environ[k]} " for k in knobs if k in os.environ)
    print(f"- command: `{env_vars}.venv/bin/python {' '.join(sys.argv)}`")
    print(f"- CPU: {cpu_model()} ({os.cpu_count()} logical cores); "
          f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', '(unset)')}")
    print(f"- torch {torch.__version__}, torchrl {torchrl.__version__}, tensordict {tensordict.__version__}, "
          f"Python {platform.python_version()}")
    print(f"- each figure: best (median) of {repeats} run(s) of ~{seconds:g} s, env-steps/s "
          f"(boat-steps per second)\n")
    for threads in args.threads:
        run_tables(args, seconds, repeats, threads)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
