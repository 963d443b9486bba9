"""What a running training shows and sends: the progress bar and the logger's scalars.

Metric names (``train/episode_return``, ``train/<loss>``, ``train/exploration``, ``eval/<metric>``,
``pretrain/<metric>``) are defined in ``docs/metrics.md``.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

from omegaconf import DictConfig

from usv_torchrl.training.run_log import RunLog
from usv_torchrl.training.schedule import Counters

#: evals.csv metrics sent to the logger as ``eval/<name>`` (when numeric)
LOGGED_EVAL_METRICS = ("success", "path_length", "path_ratio", "min_clearance", "max_heading_change_deg",
                       "success_rate", "collision_rate")


#: Where ``make_logger``'s CSVLogger (``exp_name="logs"``) writes one ``step,value`` file per scalar.
SCALAR_LOG_DIR = Path("logs") / "scalars"


def cut_back_scalar_logs(run_dir: Path, frames: int) -> None:
    """Keep the logger's scalar points up to a checkpoint's ``frames`` (every point is logged at
    the frame count of its iteration), so a resumed run's curves have no repeated segment.
    TensorBoard event files are not cut: there the re-collected segment shows twice."""
    for path in sorted((Path(run_dir) / SCALAR_LOG_DIR).rglob("*.csv")):
        lines = path.read_text().splitlines(keepends=True)
        keep = [line for line in lines if line.endswith("\n") and int(line.split(",", 1)[0]) <= frames]
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text("".join(keep))
        os.replace(tmp, path)  # atomic: a kill during the cut leaves the file whole


def log_scalars(logger, prefix: str, values: Mapping[str, Any], step: int) -> None:
    """Send the numeric ``values`` as ``<prefix>/<name>`` (nothing without a logger)."""
    if logger is None:
        return
    for name, value in values.items():
        if isinstance(value, (int, float)) and value is not None:
            logger.log_scalar(f"{prefix}/{name}", float(value), step=step)


def record_evaluation(log: RunLog, logger, metrics: Mapping[str, Any], counters: Counters,
                      map_pool_limit: int | None = None) -> None:
    """Write an evaluation's ``evals.csv`` row (stamped with the counters) and its logger scalars."""
    row = dict(metrics, episode=counters.train_episodes, frames=counters.frames, updates=counters.updates,
               wall_time=round(counters.wall_time, 3), map_pool_limit=map_pool_limit)
    log.add_evaluation(row)
    log_scalars(logger, "eval", {k: row.get(k) for k in LOGGED_EVAL_METRICS}, step=counters.frames)


def log_training(logger, rows: Sequence[dict], metrics: Mapping[str, float], exploration: float, step: int) -> None:
    """One loop iteration's scalars: the finished episodes' returns, the last update's losses
    and the exploration scale (only in iterations that finished an episode or updated)."""
    if logger is None or not (rows or metrics):
        return
    for r in rows:
        logger.log_scalar("train/episode_return", r["return"], step=step)
    for k, v in metrics.items():
        logger.log_scalar(f"train/{k}", v, step=step)
    logger.log_scalar("train/exploration", exploration, step=step)


class ProgressBar:
    """A tqdm bar over the run's train-phase episodes with frames/s, mean return and success
    rate of the last 100 episodes, and the update count."""

    def __init__(self, total: int, initial: int) -> None:
        from tqdm import tqdm  # lazy: only runs with a bar pay its import

        self.bar = tqdm(total=total, initial=min(initial, total), desc="episodes", unit="ep", dynamic_ncols=True)
        self.total = total
        self.recent: list[dict] = []

    def update(self, counters: Counters, rows: Sequence[dict]) -> None:
        if rows:
            self.recent = (self.recent + list(rows))[-100:]
        self.bar.n = min(counters.train_episodes, self.total)
        if self.recent:
            n = len(self.recent)
            self.bar.set_postfix(
                fps=f"{counters.frames / max(counters.wall_time, 1e-9):.0f}",
                ret=f"{sum(r['return'] for r in self.recent) / n:.1f}",
                succ=f"{sum(r['success'] for r in self.recent) / n:.2f}",
                upd=counters.updates,
            )
        self.bar.refresh()

    def close(self) -> None:
        self.bar.close()


class _NoBar:
    def update(self, counters: Counters, rows: Sequence[dict]) -> None:
        pass


@contextmanager
def progress_bar(cfg: DictConfig, counters: Counters) -> Iterator[ProgressBar | _NoBar]:
    """The run's bar (``progress=true``, off when ``CI`` is set), closed however the loop ends."""
    if not (bool(cfg.progress) and os.environ.get("CI", "").lower() not in ("1", "true")):
        yield _NoBar()
        return
    bar = ProgressBar(int(cfg.episodes), counters.train_episodes)
    try:
        yield bar
    finally:
        bar.close()
