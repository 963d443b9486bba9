"""What the training loop counts, and when it updates, evaluates, checkpoints and widens the curriculum.

Both objects are checkpointed (``state_dict``) so that a resumed run keeps its rhythm: the update
debt carries fractional updates-per-frame across batches, and the next evaluation and checkpoint
happen at the episode counts they would have happened at without the interruption.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, fields
from typing import Any, Iterator

from omegaconf import DictConfig

from usv_torchrl.errors import ConfigError
from usv_torchrl.training.map_pool import curriculum_limit


@dataclass
class Counters:
    """The run's running totals (``wall_time``: seconds of training, across resumes)."""

    frames: int = 0
    updates: int = 0
    episodes: int = 0  # finished boat episodes, warm-up included: the row number of episodes.csv
    train_episodes: int = 0  # episodes that finished once learning had started (the run's budget)
    warmup_episodes: int = 0
    batches: int = 0  # collector iterations
    wall_time: float = 0.0

    def __post_init__(self) -> None:
        self._clock_origin = time.perf_counter() - self.wall_time

    def start_clock(self) -> None:
        """Count wall time from now on, continuing from ``wall_time`` (a resumed run's total)."""
        self._clock_origin = time.perf_counter() - self.wall_time

    def tick(self) -> None:
        self.wall_time = time.perf_counter() - self._clock_origin

    def record_episodes(self, rows: list[dict], learning: bool) -> None:
        """Number the episodes that just finished and stamp them with the counters."""
        for row in rows:
            row.update(episode=self.episodes, phase="train" if learning else "warmup", frames=self.frames,
                       updates=self.updates, wall_time=round(self.wall_time, 3))
            self.episodes += 1
            if learning:
                self.train_episodes += 1
            else:
                self.warmup_episodes += 1

    def state_dict(self) -> dict[str, Any]:
        return asdict(self)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for f in fields(self):
            setattr(self, f.name, state[f.name])


@dataclass
class Schedule:
    """When the loop stops, learns, updates, evaluates and checkpoints (from the run's config)."""

    episodes: int  # train-phase episodes of the run
    frame_budget: float  # math.inf: no frame budget
    warmup_frames: int
    updates_per_frame: float
    eval_interval: int
    checkpoint_interval: int
    pool_size: int | None = None  # generated-map runs: the training pool the curriculum widens
    curriculum_start: float = 1.0
    curriculum_ramp: float = 0.5
    # checkpointed state
    update_debt: float = 0.0
    next_eval: int = 0
    next_checkpoint: int = 0

    @classmethod
    def from_config(cls, cfg: DictConfig, pool_size: int | None = None) -> "Schedule":
        if not float(cfg.algo.updates_per_frame) >= 0:  # a negative rate would silently never update
            raise ConfigError(f"algo.updates_per_frame must be >= 0 (gradient updates per collected frame), "
                              f"got {cfg.algo.updates_per_frame!r}")
        return cls(
            episodes=int(cfg.episodes), frame_budget=int(cfg.frames) if cfg.frames else math.inf,
            warmup_frames=int(cfg.algo.warmup_frames), updates_per_frame=float(cfg.algo.updates_per_frame),
            eval_interval=int(cfg.eval.interval_episodes), checkpoint_interval=int(cfg.checkpoint.interval_episodes),
            pool_size=pool_size, curriculum_start=float(cfg.curriculum.start_fraction),
            curriculum_ramp=float(cfg.curriculum.ramp),
            next_eval=int(cfg.eval.interval_episodes), next_checkpoint=int(cfg.checkpoint.interval_episodes),
        )

    def running(self, c: Counters) -> bool:
        return c.train_episodes < self.episodes and c.frames < self.frame_budget

    def learning(self, c: Counters) -> bool:
        """Whether the warm-up (random actions, no updates) is over."""
        return c.frames >= self.warmup_frames

    def progress(self, c: Counters) -> float:
        """The fraction of the episode budget done (what annealed hyperparameters follow)."""
        return c.train_episodes / max(self.episodes, 1)

    def due_updates(self, frames: int) -> Iterator[None]:
        """Yield once per gradient update that ``frames`` newly stored frames pay for. An update
        is paid only after its body ran, so an interrupted update leaves the debt it found."""
        self.update_debt += self.updates_per_frame * frames
        while self.update_debt >= 1.0:
            yield
            self.update_debt -= 1.0

    def evaluation_due(self, c: Counters) -> bool:
        if c.train_episodes < self.next_eval:
            return False
        self.next_eval += self.eval_interval
        return True

    def checkpoint_due(self, c: Counters) -> bool:
        if c.train_episodes < self.next_checkpoint:
            return False
        self.next_checkpoint += self.checkpoint_interval
        return True

    def map_pool_limit(self, c: Counters) -> int | None:
        """How many maps of the easy-first pool resets may draw from now (``None``: no curriculum)."""
        if self.pool_size is None or self.curriculum_start >= 1.0:
            return None
        run_progress = max(c.train_episodes / max(self.episodes, 1), c.frames / self.frame_budget)
        return curriculum_limit(self.pool_size, run_progress, self.curriculum_start, self.curriculum_ramp)

    def state_dict(self) -> dict[str, Any]:
        return {"update_debt": self.update_debt, "next_eval": self.next_eval, "next_checkpoint": self.next_checkpoint}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.update_debt = state["update_debt"]
        self.next_eval = state["next_eval"]
        self.next_checkpoint = state["next_checkpoint"]


@dataclass
class BestEvaluation:
    """The best periodic evaluation so far, for ``checkpoints/best.pt``.

    Ranked by what the paper's method is for, a boat that gets there on its own: on a fixed map
    the forward boat alone reaching the goal, then a shorter forward path (``forward_path_ratio``);
    on generated maps the held-out success rate, then a shorter median path. A tie keeps the
    earlier evaluation.
    """

    score: tuple[float, float] | None = None
    episode: int | None = None  # train-phase episodes when it ran
    frames: int | None = None

    @staticmethod
    def score_of(metrics: dict[str, Any]) -> tuple[float, float]:
        def shorter(ratio) -> float:
            return -float(ratio) if isinstance(ratio, (int, float)) else -math.inf

        if "success_rate" in metrics:  # a suite of held-out maps
            return float(metrics["success_rate"]), shorter(metrics.get("median_path_ratio"))
        arrived = metrics.get("forward_outcome") == "success"
        return float(arrived), shorter(metrics.get("forward_path_ratio") if arrived else None)

    def offer(self, metrics: dict[str, Any], c: Counters) -> bool:
        """Whether ``metrics`` beat the best so far (then it becomes the best)."""
        score = self.score_of(metrics)
        if self.score is not None and score <= self.score:
            return False
        self.score, self.episode, self.frames = score, c.train_episodes, c.frames
        return True

    def state_dict(self) -> dict[str, Any]:
        return {"score": None if self.score is None else list(self.score), "episode": self.episode,
                "frames": self.frames}

    def load_state_dict(self, state: dict[str, Any] | None) -> None:
        state = state or {}  # checkpoints written before best.pt existed
        score = state.get("score")
        self.score = None if score is None else (float(score[0]), float(score[1]))
        self.episode, self.frames = state.get("episode"), state.get("frames")
