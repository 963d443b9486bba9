"""Training throughput beside a peer: seconds per gradient update and end-to-end frames/s.

    pip install -e ".[peers]"          # Stable-Baselines3, the peer
    python benchmarks/train_throughput.py --threads 1 [--updates 2000] [--frames 20000] [--profile]
    python benchmarks/train_throughput.py --threads 1 --options [--families ddpg td3] [--rounds 5]
    python benchmarks/train_throughput.py --threads 1 --compile-time [--families ddpg td3]

Both sides run in this one process, one after the other, on the same machine and torch threads,
with the same networks (actor and critic 128 x 128, ReLU), batch 256 and observation layout
(``paper_20x20``, K = 5: 35 features, 2 actions):

* **update**: seconds per gradient update from a buffer already filled with random-action
  transitions. Ours: ``algorithm.update()`` of the default ``improved_ddpg`` (prioritized
  sample, DDPGLoss, two Adam steps, SoftUpdate, priority write-back), and the same with uniform
  replay (``algo.per.alpha=0``); SB3: ``DDPG.train(gradient_steps, batch_size=256)`` (uniform
  replay, its own Polyak update).
* **end to end**: frames per second of a whole run at one update per frame after 2000 warm-up
  frames. Ours: ``usv_torchrl.train.train`` (two collectors of 16 boats, evaluation and
  checkpoints pushed past the run); SB3: ``DDPG.learn`` on ``usv_torchrl/USV-v0`` (one boat).

Prints one table and the ratios (SB3 time / ours: above 1 means ours is faster). ``--profile``
adds the time of each part of our update step and ``torch.profiler``'s top operators.

``--options`` measures instead the update-cost options of the DDPG family (``algo.optimizer_impl``,
``algo.compile``; issue 12) for each learner of ``--families``, beside SB3's
DDPG (for ``ddpg``) or TD3 (for ``td3``, same policy delay and target smoothing): every variant and
the SB3 model are timed in turn, ``--rounds`` times ``--updates / --rounds`` updates, so that a
load change on a shared machine reaches all of them; each row is the median round. The first row
is the update as it was before issue 12 (for-loop Adam, TorchRL's ``SoftUpdate`` and ``DDPGLoss``). A compiled
variant also reports the seconds of its compiling update in this process. ``--compile-time``
measures the cold (empty inductor cache) and warm (the same cache again) seconds of the compiling
update, each in a fresh process. ``--compile-overheads`` times two costs behind them: inductor's
bool-mask kernels against eager, and the guard evaluation of the compiled TorchRL loss.

``--stacked 1 2 5 10`` measures the lever "several seeds in one process" (issue 12, target 2) on
the loss itself: S default learners (each built from its own seed, each batch from its own buffer)
with their parameters stacked along a leading dimension and TorchRL's ``DDPGLoss`` run under
``torch.vmap`` (``TensorDict.to_module`` inside the vmapped function), forward and backward of
``loss_actor + loss_value``, in milliseconds per seed beside one learner's plain DDPGLoss. It also
prints whether a seed's losses and gradients in a stack of S equal its own in a stack of 1 and
in the plain loss, bit for bit (what "results identical to separate runs" would need).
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

import numpy as np
import torch

BATCH, HIDDEN, WARMUP, FILL = 256, [128, 128], 2000, 20_000


def _cpu_name() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _our_algorithm(*overrides: str, fill: int | None = None):
    from usv_torchrl.algorithms import make_algorithm
    from usv_torchrl.training.factories import load_config
    from usv_torchrl.training.run import make_environments, make_maps

    cfg = load_config(overrides=["progress=false", "logger=none", *overrides])
    envs = make_environments(cfg, make_maps(cfg))
    algorithm = make_algorithm(cfg, envs)
    # Random-action transitions, as the warm-up stores them: [N, T] rollouts of both directions.
    while len(algorithm.buffer) < (FILL if fill is None else fill):
        algorithm.store([env.rollout(64, break_when_any_done=False) for env in envs])
    return algorithm


def ours_seconds_per_update(updates: int, *overrides: str) -> float:
    algorithm = _our_algorithm(*overrides)
    for _ in range(50):  # allocator and caches warm
        algorithm.update(0.5)
    t = time.perf_counter()
    for _ in range(updates):
        algorithm.update(0.5)
    return (time.perf_counter() - t) / updates


def _sb3_model(env, family: str = "ddpg"):
    from stable_baselines3 import DDPG, TD3
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.noise import NormalActionNoise

    kw = dict(policy_kwargs={"net_arch": HIDDEN}, batch_size=BATCH, learning_starts=WARMUP, buffer_size=200_000,
              train_freq=1, gradient_steps=1, learning_rate=1e-3, tau=0.005, gamma=0.99,
              action_noise=NormalActionNoise(np.zeros(2), 0.3 * np.ones(2)), device="cpu", seed=0, verbose=0)
    if family == "td3":  # our algo.td3 defaults
        model = TD3("MlpPolicy", env, policy_delay=2, target_policy_noise=0.2, target_noise_clip=0.5, **kw)
    else:
        model = DDPG("MlpPolicy", env, **kw)
    model.set_logger(configure(None, []))
    return model


def _sb3_filled(family: str = "ddpg"):
    """An SB3 model whose buffer holds FILL random transitions, warm after 50 updates."""
    import gymnasium as gym

    import usv_torchrl  # noqa: F401  (registers usv_torchrl/USV-v0)

    env = gym.make("usv_torchrl/USV-v0", scenario="paper_20x20", min_speed=0.2, max_steps=150)
    model = _sb3_model(env, family)
    rng = np.random.default_rng(0)
    obs_dim = env.observation_space.shape[0]
    for _ in range(FILL):
        model.replay_buffer.add(rng.standard_normal((1, obs_dim)).astype(np.float32),
                                rng.standard_normal((1, obs_dim)).astype(np.float32),
                                rng.uniform(-1, 1, (1, 2)).astype(np.float32), rng.standard_normal(1),
                                np.zeros(1), [{}])
    model._current_progress_remaining = 1.0
    model.train(gradient_steps=50, batch_size=BATCH)
    return model


def sb3_seconds_per_update(updates: int) -> float:
    model = _sb3_filled()
    t = time.perf_counter()
    model.train(gradient_steps=updates, batch_size=BATCH)
    return (time.perf_counter() - t) / updates


def ours_frames_per_second(frames: int) -> tuple[float, int]:
    from usv_torchrl.train import train
    from usv_torchrl.training.factories import load_config

    run_dir = tempfile.mkdtemp(prefix="throughput_")
    cfg = load_config(overrides=[f"frames={frames}", "episodes=10000000", "eval.interval_episodes=10000000",
                                 "checkpoint.interval_episodes=10000000", "checkpoint.keep_best=false",
                                 "logger=none", "progress=false", f"run_dir={run_dir}"])
    final = train(cfg)
    return final["frames"] / final["wall_time"], final["updates"]


def sb3_frames_per_second(frames: int) -> tuple[float, int]:
    import gymnasium as gym

    env = gym.make("usv_torchrl/USV-v0", scenario="paper_20x20", min_speed=0.2, max_steps=150)
    model = _sb3_model(env)
    t = time.perf_counter()
    model.learn(total_timesteps=frames)
    return frames / (time.perf_counter() - t), int(model._n_updates)


def update_parts(updates: int) -> list[tuple[str, float]]:
    """Milliseconds of each part of our update step, timed alone on one sampled batch."""
    algorithm = _our_algorithm()
    for _ in range(30):
        algorithm.update(0.5)
    batch = algorithm.replay_sample(0.5)

    def forward_backward():
        td = algorithm.loss(batch)
        (td["loss_actor"] + td["loss_value"]).backward()

    batch.set("td_abs_error", torch.rand(BATCH))
    parts = [("whole update", lambda: algorithm.update(0.5)),
             ("prioritized sample", lambda: algorithm.replay_sample(0.5)),
             ("DDPGLoss forward", lambda: algorithm.loss(batch)), ("DDPGLoss forward + backward", forward_backward),
             ("actor Adam step", algorithm.actor_opt.step), ("critic Adam step", algorithm.critic_opt.step),
             ("SoftUpdate", algorithm.target_updater.step),
             ("priority write-back", lambda: algorithm.buffer.update_tensordict_priority(batch))]
    out = []
    for name, fn in parts:
        t = time.perf_counter()
        for _ in range(updates):
            fn()
        out.append((name, (time.perf_counter() - t) / updates * 1e3))
    return out


def adam_variants(steps: int = 300) -> list[tuple[str, bool, float]]:
    """Torch's three CPU Adam implementations on a 128 x 128 critic-sized MLP: whether each ends
    bitwise equal to the default (for-loop) one after ``steps`` updates, and ms per step."""
    def run(**kw):
        torch.manual_seed(0)
        net = torch.nn.Sequential(torch.nn.Linear(37, 128), torch.nn.ReLU(), torch.nn.Linear(128, 128),
                                  torch.nn.ReLU(), torch.nn.Linear(128, 1))
        opt = torch.optim.Adam(net.parameters(), lr=1e-3, **kw)
        g = torch.Generator().manual_seed(1)
        for _ in range(steps):
            opt.zero_grad()
            net(torch.randn(BATCH, 37, generator=g)).pow(2).mean().backward()
            opt.step()
        t = time.perf_counter()
        for _ in range(steps):
            opt.step()
        return [p.detach().clone() for p in net.parameters()], (time.perf_counter() - t) / steps * 1e3

    base, ms = run()
    out = [("default (for-loop)", True, ms)]
    for name, kw in (("foreach=True", {"foreach": True}), ("fused=True", {"fused": True})):
        params, ms = run(**kw)
        out.append((name, all(torch.equal(a, b) for a, b in zip(base, params)), ms))
    return out


#: What ``--options`` times: (label, overrides of the DDPG-family learner, rebuilt as before issue 12).
OPTION_VARIANTS: tuple[tuple[str, tuple[str, ...], bool], ...] = (
    ("before issue 12 (for-loop Adam, TorchRL SoftUpdate, TorchRL DDPGLoss)", ("algo.optimizer_impl=for_loop",), True),
    ("default (foreach Adam, foreach SoftUpdate, bound DDPGLoss)", (), False),
    ("algo.optimizer_impl=fused", ("algo.optimizer_impl=fused",), False),
    ("algo.compile=true", ("algo.compile=true",), False),
)
#: Which variants give bitwise the default's parameters (tests/test_update_speed_options.py checks it).
BITWISE = {"before issue 12 (for-loop Adam, TorchRL SoftUpdate, TorchRL DDPGLoss)",
           "default (foreach Adam, foreach SoftUpdate, bound DDPGLoss)"}


def _stock_loss(algorithm) -> None:
    """Give a DDPG-family ``algorithm`` TorchRL's own ``DDPGLoss`` (its parameter swaps on every call)
    in place of :class:`~usv_torchrl.algorithms.loss.BoundDDPGLoss`, on the same actor and critic
    (the optimizers step the same parameters), with a target updater of its own."""
    from usv_torchrl.algorithms.loss import build_loss_module, build_target_updater

    loss = build_loss_module(algorithm.actor, algorithm.critic, gamma=float(algorithm.config.gamma), bound=False)
    loss.load_state_dict(algorithm.loss.state_dict())
    algorithm.loss = algorithm.loss_forward = loss
    algorithm.target_updater = build_target_updater(loss, tau=float(algorithm.config.tau))


def _as_before_issue_12(algorithm) -> None:
    """Put TorchRL's own ``SoftUpdate`` (its per-tensor loop) and, for DDPG, ``DDPGLoss`` back; with
    ``optimizer_impl=for_loop`` the update is then the one of before issue 12."""
    from torchrl.objectives import SoftUpdate

    if algorithm.config.family == "ddpg":
        _stock_loss(algorithm)
    algorithm.target_updater = SoftUpdate(algorithm.loss, tau=float(algorithm.config.tau))


def option_rows(family: str, updates: int, rounds: int) -> tuple[list[tuple[str, float, float | None]], float]:
    """``([(variant, seconds per update, compile seconds or None)], SB3 seconds per update)`` for the
    learner ``family``; every learner is timed in turn, ``rounds`` times, and each keeps its median round."""
    learners = []
    for label, overrides, before in OPTION_VARIANTS:
        algorithm = _our_algorithm(f"algo.family={family}", *overrides)
        if before:
            _as_before_issue_12(algorithm)
        for _ in range(50):  # allocator and caches warm; a compiled variant compiles here
            algorithm.update(0.5)
        learners.append((label, algorithm))
    sb3 = _sb3_filled(family)
    per = max(1, updates // rounds)
    times: dict[str, list[float]] = {label: [] for label, _ in learners}
    times["sb3"] = []
    for _ in range(rounds):
        for label, algorithm in learners:
            t = time.perf_counter()
            for _ in range(per):
                algorithm.update(0.5)
            times[label].append((time.perf_counter() - t) / per)
        t = time.perf_counter()
        sb3.train(gradient_steps=per, batch_size=BATCH)
        times["sb3"].append((time.perf_counter() - t) / per)
    rows = [(label, statistics.median(times[label]), getattr(a.loss_forward, "compile_seconds", None))
            for label, a in learners]
    return rows, statistics.median(times["sb3"])


def compile_probe(family: str) -> dict[str, float]:
    """In this (fresh) process: seconds of the update that compiles, and of one compiled update after it."""
    algorithm = _our_algorithm(f"algo.family={family}", "algo.compile=true", fill=4 * BATCH)
    algorithm.update(0.5)  # eager: TorchRL's losses set lazy attributes on their first call
    t = time.perf_counter()
    algorithm.update(0.5)
    compiling = time.perf_counter() - t
    t = time.perf_counter()
    algorithm.update(0.5)
    return {"compile_s": compiling, "next_update_s": time.perf_counter() - t}


def compile_times(family: str, threads: int) -> tuple[float, float]:
    """Cold and warm seconds of the compiling update: two fresh processes over one new inductor cache."""
    out = []
    with tempfile.TemporaryDirectory(prefix="inductor_") as cache:
        env = {**os.environ, "TORCHINDUCTOR_CACHE_DIR": cache, "CI": "true"}
        for _ in range(2):
            proc = subprocess.run([sys.executable, __file__, "--threads", str(threads), "--compile-probe", family],
                                  env=env, capture_output=True, text=True, check=True)
            out.append(json.loads(proc.stdout.strip().splitlines()[-1])["compile_s"])
    return out[0], out[1]


def print_options(families: list[str], updates: int, rounds: int) -> None:
    peer = {"ddpg": "DDPG", "td3": "TD3"}
    for family in families:
        rows, sb3 = option_rows(family, updates, rounds)
        default = rows[1][1]
        print(f"\nalgo.family={family}: ms per update (median of {rounds} rounds of {max(1, updates // rounds)}), "
              f"beside SB3 {peer[family]}: {sb3 * 1e3:.3f} ms\n")
        print("| variant | bitwise = default | ms per update | vs default | SB3 / ours | compile s (this process) |")
        print("|---|---|---:|---:|---:|---:|")
        for label, sec, comp in rows:
            print(f"| {label} | {'yes' if label in BITWISE else 'no'} | {sec * 1e3:.3f} | {sec / default:.2f}x "
                  f"| {sb3 / sec:.2f}x | {'-' if comp is None else f'{comp:.1f}'} |")


def print_compile_times(families: list[str], threads: int) -> None:
    print("\nseconds of the update that compiles (algo.compile=true), each in a fresh process:\n")
    print("| algo.family | cold (empty inductor cache) | warm (the cold run's cache) |")
    print("|---|---:|---:|")
    for family in families:
        cold, warm = compile_times(family, threads)
        print(f"| {family} | {cold:.1f} | {warm:.1f} |")


def compile_overheads(calls: int = 300) -> list[tuple[str, float]]:
    """Two costs of ``torch.compile`` on this CPU, in ms per call: inductor's kernels that store a
    bool mask (what ReLU's backward saves) on a 256 x 128 activation, eager and compiled, and the
    guard evaluation ("TorchDynamo Cache Lookup", torch.profiler) of the compiled TorchRL DDPGLoss."""
    from torch.profiler import ProfilerActivity, profile

    def timed(fn, *args) -> float:
        for _ in range(20):
            fn(*args)
        t = time.perf_counter()
        for _ in range(calls):
            fn(*args)
        return (time.perf_counter() - t) / calls * 1e3

    x = torch.randn(BATCH, HIDDEN[0])
    out = []
    for name, fn in (("x <= 0 (bool mask)", lambda v: v <= 0),
                     ("relu(x) and its mask relu(x) <= 0", lambda v: (torch.relu(v), torch.relu(v) <= 0)),
                     ("(x <= 0).float() (float mask)", lambda v: (v <= 0).float())):
        out.append((f"{name}, eager", timed(fn, x)))
        out.append((f"{name}, compiled", timed(torch.compile(fn), x)))
    algorithm = _our_algorithm("algo.compile=true", fill=4 * BATCH)
    for _ in range(3):
        algorithm.update(0.5)
    batch = algorithm.replay_sample(0.5)
    forward = algorithm.loss_forward.compiled
    for _ in range(5):
        forward(batch)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(100):
            forward(batch)
    lookup = [e for e in prof.key_averages() if e.key == "TorchDynamo Cache Lookup"]
    out.append(("guards of the compiled DDPGLoss (TorchDynamo Cache Lookup)",
                lookup[0].cpu_time_total / lookup[0].count / 1e3 if lookup else float("nan")))
    return out


def _stacked_loss_call(loss):
    """``f(params, batch)``: ``loss`` run with ``params`` (one learner's slice under vmap).

    DDPGLoss caches the detached critic parameters of its actor loss (``_cached_detached_value_params``,
    TorchRL's ``_cache_values``): under vmap the cache would hold the first learner's, so it is
    cleared around every call."""
    def call(params, batch):
        loss._cache.clear()
        with params.to_module(loss):
            out = loss(batch)
        loss._cache.clear()
        return out.select("loss_actor", "loss_value", "pred_value")
    return call


def stacked_rows(sizes: list[int], calls: int) -> tuple[list[tuple[int, float, bool, bool]], float]:
    """Per stack size S: ms per seed of a vmapped DDPGLoss forward + backward, and whether seed 0's
    losses and gradients in the stack equal (bitwise) its stack of one and its plain loss; and
    the ms of one plain forward + backward."""
    from tensordict import TensorDict

    learners, batches = [], []
    for seed in range(max(sizes)):
        torch.manual_seed(seed)
        algorithm = _our_algorithm(fill=4 * BATCH)
        _stock_loss(algorithm)  # the vmapped call swaps the loss's own parameters in: TorchRL's DDPGLoss reads them
        learners.append(algorithm.loss)
        batches.append(algorithm.replay_sample(0.5).select("observation", "action", "priority_weight", "next",
                                                           "steps_to_next_obs", strict=False))
    call = torch.vmap(_stacked_loss_call(learners[0]), (0, 0), randomness="error")

    def stacked(n: int):
        params = torch.stack([TensorDict.from_module(loss, as_module=False) for loss in learners[:n]]).detach().clone()
        leaves = [v.requires_grad_(True) for k in ("actor_network_params", "value_network_params")
                  for v in params[k].values(True, True) if v.is_floating_point()]
        return params, leaves, torch.stack([b.clone() for b in batches[:n]])

    def step(params, leaves, batch):
        for leaf in leaves:
            leaf.grad = None
        out = call(params, batch)
        (out["loss_actor"].sum() + out["loss_value"].sum()).backward()
        return out

    def timed(fn) -> float:
        fn()  # warm
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        return (time.perf_counter() - t) / calls * 1e3

    one = stacked(1)
    out_one = step(*one)
    grads_one = [leaf.grad.clone() for leaf in one[1]]
    plain = learners[0](batches[0].clone())
    plain_equal = torch.equal(plain["loss_actor"], out_one["loss_actor"][0]) and torch.equal(
        plain["loss_value"], out_one["loss_value"][0])

    def plain_step():
        td = learners[0](batches[0].clone())
        (td["loss_actor"] + td["loss_value"]).backward()

    rows = []
    for n in sizes:
        params, leaves, batch = stacked(n)
        out = step(params, leaves, batch)
        same = (torch.equal(out["loss_actor"][0], out_one["loss_actor"][0])
                and torch.equal(out["pred_value"][0], out_one["pred_value"][0])
                and all(torch.equal(leaf.grad[0], g[0]) for leaf, g in zip(leaves, grads_one)))
        ms = timed(lambda: step(params, leaves, batch))
        rows.append((n, ms / n, same, plain_equal))
    return rows, timed(plain_step)


def profile_update(updates: int) -> str:
    from torch.profiler import ProfilerActivity, profile

    algorithm = _our_algorithm()
    for _ in range(20):
        algorithm.update(0.5)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(updates):
            algorithm.update(0.5)
    return prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=15)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--updates", type=int, default=2000, help="timed gradient updates per learner")
    ap.add_argument("--frames", type=int, default=20_000, help="frames of each end-to-end run")
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--adam", action="store_true", help="only compare torch's CPU Adam implementations")
    ap.add_argument("--options", action="store_true",
                    help="only the update-cost options (algo.optimizer_impl, compile) beside SB3")
    ap.add_argument("--families", nargs="+", default=["ddpg", "td3"], choices=["ddpg", "td3"])
    ap.add_argument("--rounds", type=int, default=5, help="--options: timing rounds over all variants")
    ap.add_argument("--compile-time", action="store_true",
                    help="only the cold and warm compile seconds of algo.compile=true (fresh processes)")
    ap.add_argument("--compile-overheads", action="store_true",
                    help="only two costs of torch.compile on this CPU (bool-mask kernels, guards)")
    ap.add_argument("--compile-probe", metavar="FAMILY", help=argparse.SUPPRESS)
    ap.add_argument("--stacked", type=int, nargs="+", metavar="S",
                    help="only the vmapped DDPGLoss of S stacked learners (ms per seed) beside the plain loss")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    os.environ.setdefault("CI", "true")  # no progress bars
    if args.compile_probe:
        print(json.dumps(compile_probe(args.compile_probe)))
        return
    print(f"machine: {_cpu_name()}, {os.cpu_count()} cores; torch {torch.__version__}, "
          f"{torch.get_num_threads()} thread(s)")

    if args.adam:
        print("\n| Adam | bitwise equal to the default | ms per step |\n|---|---|---:|")
        for name, equal, ms in adam_variants():
            print(f"| {name} | {'yes' if equal else 'no'} | {ms:.3f} |")
        return
    if args.stacked:
        rows, plain_ms = stacked_rows(sorted(set(args.stacked)), max(20, args.updates // 20))
        print(f"\nplain DDPGLoss forward + backward, one learner: {plain_ms:.2f} ms")
        print("\n| learners stacked (S) | ms per seed, vmapped DDPGLoss forward + backward | vs plain "
              "| seed 0 bitwise = its stack of 1 | stack of 1 bitwise = plain loss |\n|---:|---:|---:|---|---|")
        for n, ms, same, plain_equal in rows:
            yes = {True: "yes", False: "no"}
            print(f"| {n} | {ms:.2f} | {plain_ms / ms:.2f}x | {yes[same]} | {yes[plain_equal]} |")
        return
    if args.compile_overheads:
        print("\n| torch.compile cost | ms per call |\n|---|---:|")
        for name, ms in compile_overheads():
            print(f"| {name} | {ms:.3f} |")
        return
    if args.options or args.compile_time:
        if args.options:
            print_options(args.families, args.updates, args.rounds)
        if args.compile_time:
            print_compile_times(args.families, args.threads)
        return
    per = ours_seconds_per_update(args.updates)
    uniform = ours_seconds_per_update(args.updates, "algo.per.alpha=0")
    sb3 = sb3_seconds_per_update(args.updates)
    ours_fps, ours_updates = ours_frames_per_second(args.frames)
    sb3_fps, sb3_updates = sb3_frames_per_second(args.frames)

    print("\n| measure | usv-torchrl | SB3 DDPG | SB3 / ours |")
    print("|---|---:|---:|---:|")
    print(f"| ms per update, prioritized replay | {per * 1e3:.3f} | {sb3 * 1e3:.3f} (uniform) | {sb3 / per:.2f}x |")
    print(f"| ms per update, uniform replay | {uniform * 1e3:.3f} | {sb3 * 1e3:.3f} | {sb3 / uniform:.2f}x |")
    print(f"| end-to-end frames/s ({args.frames} frames, 1 update/frame) | {ours_fps:.0f} ({ours_updates} updates) "
          f"| {sb3_fps:.0f} ({sb3_updates} updates) | {ours_fps / sb3_fps:.2f}x (ours / SB3) |")
    if args.profile:
        print("\n| part of our update step | ms |\n|---|---:|")
        for name, ms in update_parts(min(args.updates, 500)):
            print(f"| {name} | {ms:.3f} |")
        print("\nour update step, top operators by self CPU time:\n")
        print(profile_update(min(args.updates, 500)))


if __name__ == "__main__":
    main()
