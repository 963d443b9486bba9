"""The run log: the two CSV files a training run writes, their columns, and reading them back.

Pure ``csv`` (no torch), so reports and convergence metrics read logs without the simulator.
Every column is defined in ``docs/metrics.md`` ("Training log columns").

* ``episodes.csv``: one row per finished boat episode, both directions, in the order the
  episodes finished: :func:`episode_fields` (outcome, one ``term_<name>`` per reward term,
  then the run's counters when the episode finished).
* ``evals.csv``: one row per periodic evaluation: :data:`EVAL_FIELDS` (the counters when it ran,
  then the evaluation's metrics).

A resumed run cuts both files back to its checkpoint (:meth:`RunLog.cut_back`) so that the rows
of the lost segment are written again, once, by the resumed run.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Iterable, Mapping, Sequence

#: What ended the episode, per row of ``episodes.csv``.
EPISODE_OUTCOME_FIELDS = ("episode", "phase", "direction", "return", "steps", "success", "collision")
#: The run's counters when the episode finished (``wall_time``: seconds since the run started).
EPISODE_CLOCK_FIELDS = ("frames", "updates", "wall_time")
#: The counters of ``evals.csv`` rows (``episode``: train-phase episodes finished when it ran).
EVAL_COUNTER_FIELDS = ("episode", "frames", "updates", "wall_time")
#: The evaluation metrics of ``evals.csv`` rows (a fixed-map run fills the path metrics and what
#: each greedy boat did alone, a generated-map run the suite rates and the curriculum's
#: ``map_pool_limit``).
EVAL_METRIC_FIELDS = ("success", "mode", "path_length", "path_ratio", "min_clearance", "max_heading_change_deg",
                      "forward_outcome", "backward_outcome", "forward_path_ratio",
                      "success_rate", "collision_rate", "map_pool_limit")
EVAL_FIELDS = EVAL_COUNTER_FIELDS + EVAL_METRIC_FIELDS
#: Columns whose values differ between two runs of the same seed (the rest is bit for bit equal).
WALL_CLOCK_FIELDS = ("wall_time",)

EPISODES_FILE = "episodes.csv"
EVALS_FILE = "evals.csv"


def episode_fields(reward_terms: Sequence[str]) -> tuple[str, ...]:
    """The columns of ``episodes.csv`` for an env whose reward has the named terms."""
    return EPISODE_OUTCOME_FIELDS + tuple(f"term_{k}" for k in reward_terms) + EPISODE_CLOCK_FIELDS


def read_rows(path: str | os.PathLike) -> list[dict[str, str]]:
    """The rows of a CSV log as string dicts (``[]`` when the file does not exist). A last line
    without its line end is a row torn by a kill in the middle of an append: it is left out."""
    path = Path(path)
    if not path.exists():
        return []
    with path.open(newline="") as f:
        text = f.read()
    if not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    return list(csv.DictReader(io.StringIO(text, newline="")))


def append_rows(path: str | os.PathLike, fields: Sequence[str], rows: Iterable[Mapping]) -> None:
    """Append ``rows`` to a CSV log, writing the header first if the file is new. Keys of a row
    that are not in ``fields`` are dropped; missing ones are written empty."""
    path = Path(path)
    new = not path.exists()
    with path.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(fields), extrasaction="ignore")
        if new:
            writer.writeheader()
        writer.writerows(rows)


def write_rows(path: str | os.PathLike, fields: Sequence[str], rows: Iterable[Mapping]) -> None:
    """Write a CSV log anew (header and ``rows``), creating its folder. The new file replaces the
    old one atomically, so a kill during the write leaves the old file, never a partial one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    if tmp.exists():
        tmp.unlink()
    append_rows(tmp, fields, rows)
    os.replace(tmp, path)


class RunLog:
    """``episodes.csv`` and ``evals.csv`` of one run directory."""

    def __init__(self, run_dir: str | os.PathLike, reward_terms: Sequence[str]) -> None:
        self.run_dir = Path(run_dir)
        self.episodes_path = self.run_dir / EPISODES_FILE
        self.evals_path = self.run_dir / EVALS_FILE
        self.episode_fields = episode_fields(reward_terms)

    @staticmethod
    def holds_run(run_dir: str | os.PathLike) -> bool:
        """Whether ``run_dir`` already holds a run's log (a new run must not write into it)."""
        run_dir = Path(run_dir)
        return (run_dir / EPISODES_FILE).exists() or (run_dir / EVALS_FILE).exists()

    def add_episodes(self, rows: Sequence[Mapping]) -> None:
        if rows:
            append_rows(self.episodes_path, self.episode_fields, rows)

    def add_evaluation(self, row: Mapping) -> None:
        append_rows(self.evals_path, EVAL_FIELDS, [row])

    def episodes(self) -> list[dict[str, str]]:
        return read_rows(self.episodes_path)

    def evaluations(self) -> list[dict[str, str]]:
        return read_rows(self.evals_path)

    def evaluated_at(self, frames: int) -> bool:
        """Whether the last evaluation row was written at ``frames`` collected frames."""
        rows = self.evaluations()
        return bool(rows) and int(rows[-1]["frames"]) == int(frames)

    def cut_back(self, episodes: int, frames: int) -> None:
        """Keep the rows a checkpoint taken after ``episodes`` episodes and ``frames`` frames
        knows of: later rows belong to the segment a resumed run collects again. Each file is
        replaced atomically (a kill during the cut leaves it whole)."""
        for path, fields, keep in (
            (self.episodes_path, self.episode_fields, lambda r: int(r["episode"]) < episodes),
            (self.evals_path, EVAL_FIELDS, lambda r: int(r["frames"]) <= frames),
        ):
            if path.exists():
                write_rows(path, fields, [r for r in read_rows(path) if keep(r)])
