"""Training throughput beside a peer: seconds per gradient update and end-to-end frames/s.

    pip install -e ".[peers]"          # Stable-Baselines3, the peer
    python benchmarks/train_throughput.py --threads 1 [--updates 2000] [--frames 20000] [--profile]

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
"""

from __future__ import annotations

import argparse
import os
import platform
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


def _our_algorithm(*overrides: str):
    from usv_torchrl.algorithms import make_algorithm
    from usv_torchrl.training.factories import load_config
    from usv_torchrl.training.run import make_environments, make_maps

    cfg = load_config(overrides=["progress=false", "logger=none", *overrides])
    envs = make_environments(cfg, make_maps(cfg))
    algorithm = make_algorithm(cfg, envs)
    # Random-action transitions, as the warm-up stores them: [N, T] rollouts of both directions.
    while len(algorithm.buffer) < FILL:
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


def _sb3_model(env):
    from stable_baselines3 import DDPG
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.noise import NormalActionNoise

    model = DDPG("MlpPolicy", env, policy_kwargs={"net_arch": HIDDEN}, batch_size=BATCH, learning_starts=WARMUP,
                 buffer_size=200_000, train_freq=1, gradient_steps=1, learning_rate=1e-3, tau=0.005, gamma=0.99,
                 action_noise=NormalActionNoise(np.zeros(2), 0.3 * np.ones(2)), device="cpu", seed=0, verbose=0)
    model.set_logger(configure(None, []))
    return model


def sb3_seconds_per_update(updates: int) -> float:
    import gymnasium as gym

    import usv_torchrl  # noqa: F401  (registers usv_torchrl/USV-v0)

    env = gym.make("usv_torchrl/USV-v0", scenario="paper_20x20", min_speed=0.2, max_steps=150)
    model = _sb3_model(env)
    rng = np.random.default_rng(0)
    obs_dim = env.observation_space.shape[0]
    for _ in range(FILL):
        model.replay_buffer.add(rng.standard_normal((1, obs_dim)).astype(np.float32),
                                rng.standard_normal((1, obs_dim)).astype(np.float32),
                                rng.uniform(-1, 1, (1, 2)).astype(np.float32), rng.standard_normal(1),
                                np.zeros(1), [{}])
    model._current_progress_remaining = 1.0
    model.train(gradient_steps=50, batch_size=BATCH)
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
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    os.environ.setdefault("CI", "true")  # no progress bars
    print(f"machine: {_cpu_name()}, {os.cpu_count()} cores; torch {torch.__version__}, "
          f"{torch.get_num_threads()} thread(s)")

    if args.adam:
        print("\n| Adam | bitwise equal to the default | ms per step |\n|---|---|---:|")
        for name, equal, ms in adam_variants():
            print(f"| {name} | {'yes' if equal else 'no'} | {ms:.3f} |")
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
