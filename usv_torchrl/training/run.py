"""A training run's lifetime outside the loop: its directory, its maps, its checkpoints, its stop.

* :func:`open_run`: a new run directory (refusing one that already holds a run), or the directory,
  config and checkpoint of the run being resumed, with its logs cut back to that checkpoint.
* :class:`RunParts`: the pieces a checkpoint saves and a resume restores, in one place.
* :func:`checkpoint_on_stop`: SIGTERM or Ctrl-C end the loop iteration, write a checkpoint and
  exit with status 130, so a killed job continues with ``resume=``.
"""

from __future__ import annotations

import signal
import sys
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Sequence

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector

from usv_torchrl.algorithms import Algorithm
from usv_torchrl.envs.rewards import REWARD_TERMS
from usv_torchrl.envs.usv_env import USVEnv
from usv_torchrl.errors import ConfigError, RunDirectoryError
from usv_torchrl.scenario import Scenario
from usv_torchrl.training.checkpoint import load_checkpoint, read_header, rng_state, save_checkpoint, set_rng_state
from usv_torchrl.training.episodes import EpisodeTracker
from usv_torchrl.training.factories import DIRECTIONS, load_map_pool, load_scenario, make_environment
from usv_torchrl.training.progress import cut_back_scalar_logs
from usv_torchrl.training.run_log import RunLog
from usv_torchrl.training.schedule import BestEvaluation, Counters, Schedule

#: Keys a resumed run takes from its command line (run length and display); the rest of the
#: config is the interrupted run's own.
RESUME_OVERRIDABLE = ("episodes", "frames", "progress", "logger", "threads")


def _overridden(key: str, cfg: DictConfig, saved: DictConfig) -> bool:
    """Whether ``key=...`` was given on this job's command line (from Python: whether it differs)."""
    try:
        overrides = HydraConfig.get().overrides.task
    except ValueError:  # not under a Hydra app (train() called from Python)
        return cfg.get(key) != saved.get(key)
    return any(o.split("=", 1)[0].lstrip("+~") == key for o in overrides)


@dataclass
class Run:
    """A run directory: its config, its log and, when resumed, the checkpoint it continues from."""

    cfg: DictConfig
    dir: Path
    log: RunLog
    resumed_from: dict[str, Any] | None = None


#: Overrides that a resumed run cannot honour (it keeps the config it was started with), and the
#: header entry each must agree with: a conflicting value is refused rather than silently ignored.
RESUME_MUST_AGREE = {"algo": "family", "algo.family": "family", "env.k_nearest": "k_nearest",
                     "env.guidance": "guidance"}


def _refuse_conflicting_overrides(cfg: DictConfig) -> None:
    """Refuse ``resume=`` with an algorithm family or observation layout other than the checkpoint's."""
    try:
        given = {o.split("=", 1)[0].lstrip("+~") for o in HydraConfig.get().overrides.task}
    except ValueError:  # not under a Hydra app (train() called from Python): nothing was given
        return
    wanted = {"family": cfg.algo.family, "guidance": cfg.env.guidance,
              "k_nearest": None if cfg.env.k_nearest in (None, "all") else int(cfg.env.k_nearest)}
    expect = {entry: wanted[entry] for key, entry in RESUME_MUST_AGREE.items() if key in given}
    if expect:
        read_header(cfg.resume, expect=expect)  # CheckpointError naming what differs


def _current_layout(saved: DictConfig) -> DictConfig:
    """A config saved before ``env.direction`` left the schema: drop that key (every collector
    set its own direction, so the saved value never took effect) and give ``env.shaping_gamma``
    the value the envs really used, ``algo.gamma`` (it was patched in at build time)."""
    if "direction" in saved.get("env", {}):
        del saved.env["direction"]
        saved.env.shaping_gamma = saved.algo.gamma
    return saved


def open_run(cfg: DictConfig) -> Run:
    """Open a new run, or the interrupted run that ``cfg.resume`` names (its directory and config,
    with run length and display settings from this command line). Writes ``config.yaml``."""
    state = load_checkpoint(cfg.resume, trust=bool(cfg.get("trust_checkpoint"))) if cfg.resume else None
    if state is not None:
        _refuse_conflicting_overrides(cfg)
        run_dir = Path(state["run_dir"])
        saved = _current_layout(OmegaConf.create(state["config"]))
        for key in RESUME_OVERRIDABLE:
            if _overridden(key, cfg, saved):
                saved[key] = cfg[key]
        saved.resume = cfg.resume
        cfg = saved
    else:
        run_dir = Path(cfg.run_dir) if cfg.run_dir else Path(HydraConfig.get().runtime.output_dir)
        # Checked before anything is written: a refused run must not overwrite the old run's config.yaml.
        if RunLog.holds_run(run_dir):
            raise RunDirectoryError(f"{run_dir} already holds a run; pass resume={run_dir} to continue it")
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    return Run(cfg, run_dir, RunLog(run_dir, REWARD_TERMS), state)


@dataclass
class RunMaps:
    """The water of a run: one fixed map, or a generated pool (training resets draw from it, easy
    maps first) and the held-out maps of its evaluations."""

    scenario: Scenario  # the map a checkpoint names (a generated run: its first held-out map)
    pool: Sequence[Scenario] | None = None
    held_out: Sequence[Scenario] | None = None


def make_maps(cfg: DictConfig) -> RunMaps:
    generated = load_map_pool(cfg)
    if generated is None:
        return RunMaps(load_scenario(cfg))
    pool, held_out, _ = generated
    return RunMaps(held_out[0], pool, held_out)


def make_environments(cfg: DictConfig, maps: RunMaps) -> list[USVEnv]:
    """One batched env per search direction (``algo.collectors`` of them), each seeded apart."""
    k = int(cfg.algo.collectors)
    if k not in (1, 2):
        raise ConfigError(f"algo.collectors must be 1 or 2, got {k}")
    extra = {} if maps.pool is None else {"map_sampling": "per_reset"}
    envs = [make_environment(cfg, maps.pool or maps.scenario, direction=d, **extra) for d in DIRECTIONS[:k]]
    for i, env in enumerate(envs):
        env.set_seed(int(cfg.seed) * 1000 + i)
    return envs


def pool_limit(envs: Sequence[USVEnv]) -> int | None:
    """How many maps of the pool resets draw from now (``None`` on a fixed map): evals.csv's
    ``map_pool_limit``."""
    return envs[0].map_pool_limit if envs[0].config.map_sampling == "per_reset" else None


def collector_state(collector: Collector, env: USVEnv) -> dict[str, Any]:
    """What a collector needs to yield the very batch it would have yielded next: its own state,
    its env's simulator state, and the in-flight observation (TorchRL's ``Collector._carrier``,
    which ``Collector.state_dict`` leaves out)."""
    return {"collector": collector.state_dict(), "env": env.get_sim_state(), "carrier": collector._carrier.clone()}


def restore_collector(collector: Collector, env: USVEnv, state: dict[str, Any]) -> None:
    collector.load_state_dict(state["collector"], strict=False)
    env.set_sim_state(state["env"])
    collector._carrier = state["carrier"]


@dataclass
class RunParts:
    """The built pieces of a run: what a checkpoint saves and a resume restores."""

    run: Run
    maps: RunMaps
    envs: list[USVEnv]
    algorithm: Algorithm
    collectors: list[Collector]
    trackers: list[EpisodeTracker]
    counters: Counters
    schedule: Schedule
    env_options: dict[str, Any]  # the options an evaluation env of this run's actor needs
    best: BestEvaluation = field(default_factory=BestEvaluation)

    def finished_episodes(self, batches: Sequence) -> list[dict]:
        """The rows of the episodes that finished in this iteration's batches (collector order)."""
        return [row for batch, tracker in zip(batches, self.trackers) for row in tracker.update(batch)]

    def widen_curriculum(self) -> None:
        """Let resets draw from as much of the easy-first pool as the run's progress allows."""
        limit = self.schedule.map_pool_limit(self.counters)
        if limit is not None:
            for env in self.envs:
                env.set_map_pool_limit(limit)

    def checkpoint(self, tag: str = "last") -> Path:
        cfg = self.run.cfg
        state = {
            "run_dir": str(self.run.dir),
            "config": OmegaConf.to_container(cfg, resolve=True),
            "observation_dim": self.envs[0].observation_dim,
            "env_options": self.env_options,
            "scenario": self.maps.scenario.to_dict(),
            "algorithm": self.algorithm.state_dict(with_buffer=bool(cfg.checkpoint.save_buffer)),
            "counters": self.counters.state_dict() | self.schedule.state_dict(),
            "best": self.best.state_dict(),
            "rng": rng_state(),
            "collectors": [
                collector_state(c, e) | {"tracker": t.state_dict()}
                for c, e, t in zip(self.collectors, self.envs, self.trackers)
            ],
        }
        return save_checkpoint(self.run.dir / "checkpoints" / f"{tag}.pt", state)

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from ``state`` (a checkpoint of this run); rows logged after it are cut."""
        self.algorithm.load_state_dict(state["algorithm"])
        self.counters.load_state_dict(state["counters"])
        self.schedule.load_state_dict(state["counters"])
        self.best.load_state_dict(state.get("best"))
        for env, coll, tracker, st in zip(self.envs, self.collectors, self.trackers, state["collectors"]):
            restore_collector(coll, env, st)
            tracker.load_state_dict(st["tracker"])
        set_rng_state(state["rng"])
        self.run.log.cut_back(episodes=self.counters.episodes, frames=self.counters.frames)
        cut_back_scalar_logs(self.run.dir, self.counters.frames)

    def keep_if_best(self, metrics: dict[str, Any]) -> None:
        """Write ``checkpoints/best.pt`` when ``metrics`` beat every earlier evaluation of the run
        (``BestEvaluation``; with ``checkpoint.keep_best``)."""
        if self.best.offer(metrics, self.counters) and self.run.cfg.checkpoint.get("keep_best", True):
            self.checkpoint("best")

    def best_summary(self) -> dict[str, Any]:
        """Where the best evaluation was (its row in evals.csv has the same ``frames``)."""
        kept = self.best.frames is not None and self.run.cfg.checkpoint.get("keep_best", True)
        return {"episode": self.best.episode, "frames": self.best.frames,
                "checkpoint": str(self.run.dir / "checkpoints" / "best.pt") if kept else None}

    def shutdown(self) -> None:
        for c in self.collectors:
            c.shutdown()


class _Stop(Exception):
    """Raised at the end of the loop iteration in which SIGTERM arrived, so that a killed run saves
    a consistent checkpoint first (raising inside the handler could stop the run mid-iteration,
    e.g. after a batch was collected but before its episodes and counters were recorded)."""


class StopRequest:
    """Set by SIGTERM; :meth:`check` ends the loop at a consistent point."""

    def __init__(self) -> None:
        self.signals: list[int] = []

    def check(self) -> None:
        if self.signals:
            raise _Stop()


@contextmanager
def checkpoint_on_stop(parts: RunParts) -> Iterator[StopRequest]:
    """Inside: SIGTERM asks the loop to stop (``StopRequest.check``). On that stop or on Ctrl-C:
    checkpoint, shut the collectors down and exit with status 130 (resume with ``resume=``)."""
    stop = StopRequest()
    previous = signal.signal(signal.SIGTERM, lambda signum, _frame: stop.signals.append(signum))
    try:
        yield stop
    except (KeyboardInterrupt, _Stop):
        parts.counters.tick()
        path = parts.checkpoint()
        parts.shutdown()
        print(f"interrupted: checkpoint written to {path}; continue with resume={parts.run.dir}", file=sys.stderr)
        raise SystemExit(130)
    finally:
        signal.signal(signal.SIGTERM, previous)
