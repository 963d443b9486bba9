"""Convergence metrics of a training run, from its per-episode log and its periodic evaluations.

Pure numpy and the ``csv`` module (no pandas, no torch). Definitions in ``docs/metrics.md``.

Its inputs are the run log (``usv_torchrl.training.run_log``): ``episodes.csv`` rows (this
module reads ``episode``, ``phase``, ``return``, ``success``, ``frames``, ``wall_time``) and
``evals.csv`` rows (``episode``: train-phase episodes finished when it ran, ``success``, and
optionally ``frames`` and ``wall_time``). Columns are defined in ``docs/metrics.md``.
"""

from __future__ import annotations

import math
import os
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from usv_torchrl.training.run_log import read_rows, write_rows

__all__ = [
    "moving_average",
    "final_level",
    "convergence_episode",
    "solved_episode",
    "convergence_report",
    "as_columns",
    "read_episode_csv",
    "write_episode_csv",
]

_SCALES = ("max", "final", "range")


# ----------------------------------------------------------------------------------------------
# curves
# ----------------------------------------------------------------------------------------------


def moving_average(x, window: int) -> np.ndarray:
    """Trailing moving average: ``out[k] = mean(x[max(0, k - window + 1) : k + 1])``.

    The first ``window - 1`` entries average the episodes available so far (no padding, no
    NaN), so ``out`` has the length of ``x``.
    """
    x = np.asarray(x, dtype=np.float64).reshape(-1)
    window = int(window)
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    if x.size == 0:
        return np.zeros(0)
    c = np.concatenate([[0.0], np.cumsum(x)])
    k = np.arange(1, x.size + 1)
    lo = np.maximum(k - window, 0)
    return (c[k] - c[lo]) / (k - lo)


def final_level(returns, final_fraction: float = 0.10) -> float:
    """Mean of the last ``ceil(final_fraction * n)`` returns (at least one)."""
    r = np.asarray(returns, dtype=np.float64).reshape(-1)
    if r.size == 0:
        raise ValueError("final_level of an empty curve")
    if not 0.0 < final_fraction <= 1.0:
        raise ValueError(f"final_fraction must be in (0, 1], got {final_fraction}")
    m = max(1, int(math.ceil(final_fraction * r.size - 1e-9)))
    return float(r[-m:].mean())


def convergence_episode(
    returns,
    window: int = 50,
    tolerance: float = 0.05,
    final_fraction: float = 0.10,
    scale: str = "max",
) -> int | None:
    """First episode from which the moving-average return stays near its final level.

    Args:
        returns: ``[n]`` episode returns, in the order the episodes finished, counted from the
            first learning update on (index 0 is the first train-phase episode).
        window: moving-average window (episodes), trailing (:func:`moving_average`).
        tolerance: relative half-width of the band (0.05: 5 %).
        final_fraction: the final level is the mean of the last ``final_fraction`` of the
            episodes (:func:`final_level`).
        scale: what the tolerance is relative to; see below. ``"max"`` (default),
            ``"final"`` or ``"range"``.

    Returns:
        The smallest index ``K`` such that ``|ma[k] - final| <= band`` for *every*
        ``k >= K`` up to the last episode, where ``ma = moving_average(returns, window)``.
        ``None`` when the last moving-average value is itself outside the band (the curve is
        still moving at the end) or when there are fewer than ``window`` episodes.

    The band is ``tolerance * S`` with

    * ``scale="final"``: ``S = |final|`` -- the literal "within 5 % of the final level";
    * ``scale="range"``: ``S = max(ma[window-1:]) - min(ma[window-1:])``, the range of the
      fully-windowed moving average -- the settling-time convention of control engineering
      (the band is 5 % of the distance the curve travelled);
    * ``scale="max"`` (default): ``S = max(|final|, range)``.

    Why ``"max"``: "within 5 % of the final level" means nothing when the final level is near
    0: returns that rise from -200 to about 0 would need the average to settle in a band of
    almost zero width, so the answer would be decided by noise (or change with an arbitrary
    reward offset). Taking the larger of the two scales keeps the literal 5 %-of-final band whenever
    the final level dominates the curve's range (including the constant and near-constant
    curves that are converged from the start), and falls back to 5 % of the curve's travel
    otherwise, which is scale-free and well defined at a final level of exactly 0. The range
    is taken over full windows only, so the few noisy partial-window averages at the start do
    not widen the band. A floor of ``1e-9 * max(1, max|returns|)`` absorbs float round-off for
    a constant curve.
    """
    if scale not in _SCALES:
        raise ValueError(f"scale must be one of {_SCALES}, got {scale!r}")
    if not tolerance >= 0.0:
        raise ValueError(f"tolerance must be >= 0, got {tolerance}")
    r = np.asarray(returns, dtype=np.float64).reshape(-1)
    window = int(window)
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    if r.size < window or r.size == 0:
        return None
    if not np.all(np.isfinite(r)):
        raise ValueError("returns must be finite")
    ma = moving_average(r, window)
    final = final_level(r, final_fraction)
    full = ma[window - 1 :]
    spread = float(full.max() - full.min())
    s = {"final": abs(final), "range": spread, "max": max(abs(final), spread)}[scale]
    band = tolerance * s + 1e-9 * max(1.0, float(np.abs(r).max()))
    outside = np.flatnonzero(np.abs(ma - final) > band)
    if outside.size == 0:
        return 0
    k = int(outside[-1]) + 1
    return k if k < r.size else None


def solved_episode(eval_episodes, eval_success) -> int | None:
    """First evaluation from which every periodic greedy evaluation succeeded, to the end.

    ``eval_episodes [E]`` are the episodes at which the evaluations ran (sorted here, stably),
    ``eval_success [E]`` their outcomes. Returns the episode of the first evaluation ``e`` such
    that evaluations ``e, e+1, ..., E-1`` all succeeded (``e`` included); ``None`` when there
    is no evaluation or the last one failed.
    """
    ep = np.asarray(eval_episodes).reshape(-1)
    i = _solved_row(ep, eval_success)
    return None if i is None else int(ep[i])


def _solved_row(eval_episodes, eval_success) -> int | None:
    """Row (in the given order) of the evaluation :func:`solved_episode` returns, or ``None``."""
    ep = np.asarray(eval_episodes).reshape(-1)
    ok = _convert(np.asarray(eval_success).reshape(-1)).astype(bool)  # "False" -> False
    if ep.shape != ok.shape:
        raise ValueError(f"eval_episodes {ep.shape} and eval_success {ok.shape} differ in shape")
    if ep.size == 0:
        return None
    order = np.argsort(ep, kind="stable")
    ok = ok[order]
    if not ok[-1]:
        return None
    failed = np.flatnonzero(~ok)
    return int(order[int(failed[-1]) + 1 if failed.size else 0])


# ----------------------------------------------------------------------------------------------
# logs
# ----------------------------------------------------------------------------------------------


def as_columns(rows) -> dict[str, np.ndarray]:
    """A log as a dict of numpy columns.

    ``rows`` is a mapping of column name -> sequence (a dict of arrays, a pandas DataFrame) or
    an iterable of row mappings (``csv.DictReader`` rows, dicts); all rows must have the same
    keys. Columns are converted with :func:`_convert` (bool / int / float / str).
    """
    if rows is None:
        return {}
    if hasattr(rows, "keys") and not isinstance(rows, (list, tuple)):
        return {str(k): _convert(rows[k]) for k in rows.keys()}
    rows = list(rows)
    if not rows:
        return {}
    keys = list(rows[0].keys())
    return {k: _convert([row[k] for row in rows]) for k in keys}


_TRUE = {"true", "t", "yes", "y"}
_FALSE = {"false", "f", "no", "n"}


def _convert(values) -> np.ndarray:
    """A column as a typed numpy array; strings (from CSV) are parsed.

    Non-string arrays are returned as they are. A column of strings becomes bool when every
    value is one of true/false/yes/no (any case), else int when every value parses as an int,
    else float, else it stays a string column. Empty strings in a numeric column become NaN
    (float).
    """
    arr = np.asarray(values)
    if arr.dtype.kind not in "USO":
        return arr
    strs = [str(v).strip() for v in arr.reshape(-1)]
    low = [s.lower() for s in strs]
    if strs and all(s in _TRUE or s in _FALSE for s in low):
        return np.array([s in _TRUE for s in low], dtype=bool)
    try:
        return np.array([int(s) for s in strs], dtype=np.int64)
    except ValueError:
        pass
    try:
        return np.array([float(s) if s else math.nan for s in strs], dtype=np.float64)
    except ValueError:
        return np.array(strs, dtype=str)


def read_episode_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a log CSV (header row + one row per episode/evaluation) into typed columns."""
    return as_columns(read_rows(path))


def write_episode_csv(
    path: str | os.PathLike,
    rows: Iterable[Mapping[str, Any]] | Mapping[str, Sequence],
    columns: Sequence[str] | None = None,
) -> None:
    """Write ``rows`` (row dicts, or a dict of columns) as CSV with a header, in the order of
    ``columns`` (default: the rows' own key order). Bools are written ``True``/``False``."""
    if hasattr(rows, "keys") and not isinstance(rows, (list, tuple)):
        keys = list(rows.keys())
        n = len(rows[keys[0]]) if keys else 0
        row_list = [{k: _py(rows[k][i]) for k in keys} for i in range(n)]
    else:
        row_list = [{k: _py(v) for k, v in r.items()} for r in rows]
        keys = list(row_list[0].keys()) if row_list else list(columns or ())
    write_rows(path, list(columns) if columns is not None else keys, row_list)


def _py(v):
    return v.item() if isinstance(v, np.generic) else v


# ----------------------------------------------------------------------------------------------
# report
# ----------------------------------------------------------------------------------------------


def _at(col: np.ndarray | None, index: int | None, kind=float):
    if col is None or index is None:
        return None
    v = float(col[index])
    if not math.isfinite(v):
        return None
    return int(v) if kind is int else v


def convergence_report(
    log_rows,
    eval_rows=None,
    window: int = 50,
    tolerance: float = 0.05,
    final_fraction: float = 0.10,
    scale: str = "max",
) -> dict:
    """Convergence summary of a run (JSON-friendly; keys documented in ``docs/metrics.md``).

    Args:
        log_rows: the per-episode training log (``episodes.csv``; see the module docstring), rows
            in the order the episodes finished. ``phase`` may be missing
            (every row is then a train episode).
        eval_rows: the periodic greedy evaluations (``episode``, ``success``, optional
            ``frames``, ``wall_time``), or ``None``.
        window, tolerance, final_fraction, scale: passed to :func:`convergence_episode`.

    Episodes are counted over both collectors (both directions) from the first learning
    update on: only ``phase == "train"`` rows enter the return curve, index 0 is the first of
    them; the random warm-up episodes are counted separately in ``warmup_episodes``.
    ``convergence_frames`` / ``convergence_seconds`` are the ``frames`` / ``wall_time`` of the
    log row at ``convergence_episode`` (totals of the whole run, warm-up included);
    ``solved_frames`` / ``solved_seconds`` those of the solving evaluation row, when the
    evaluation log has them.
    """
    log = as_columns(log_rows)
    n_rows = len(log["return"]) if "return" in log else 0
    if "phase" in log:
        phase = np.char.lower(np.asarray(log["phase"]).astype(str))
        train = phase == "train"
        warmup = phase == "warmup"
    else:
        train = np.ones(n_rows, dtype=bool)
        warmup = np.zeros(n_rows, dtype=bool)
    idx = np.flatnonzero(train)
    returns = np.asarray(log["return"], dtype=np.float64)[idx] if n_rows else np.zeros(0)

    k = convergence_episode(returns, window, tolerance, final_fraction, scale)
    row = int(idx[k]) if k is not None else None
    out: dict = {
        "convergence_episode": k,
        "convergence_frames": _at(log.get("frames"), row, int),
        "convergence_seconds": _at(log.get("wall_time"), row, float),
        "final_return": final_level(returns, final_fraction) if returns.size else None,
        "convergence_window": int(window),
        "convergence_tolerance": float(tolerance),
        "convergence_scale": scale,
        "warmup_episodes": int(warmup.sum()),
        "train_episodes": int(idx.size),
    }
    if "success" in log and idx.size:
        succ = np.asarray(log["success"]).astype(bool)[idx]
        m = max(1, int(math.ceil(final_fraction * idx.size - 1e-9)))
        out["final_success_rate"] = float(succ[-m:].mean())
    else:
        out["final_success_rate"] = None

    ev = as_columns(eval_rows) if eval_rows is not None else {}
    solved_row = None
    if "episode" in ev and "success" in ev:
        solved_row = _solved_row(ev["episode"], ev["success"])
    out["solved_episode"] = _at(ev.get("episode"), solved_row, int)
    out["solved_frames"] = _at(ev.get("frames"), solved_row, int)
    out["solved_seconds"] = _at(ev.get("wall_time"), solved_row, float)
    # The paper's own question: from which evaluation on does the forward boat alone always arrive?
    forward_row = None
    if "episode" in ev and "forward_outcome" in ev and ev["forward_outcome"].dtype.kind == "U":
        forward_row = _solved_row(ev["episode"], ev["forward_outcome"] == "success")
    out["forward_solved_episode"] = _at(ev.get("episode"), forward_row, int)
    out["forward_solved_frames"] = _at(ev.get("frames"), forward_row, int)
    out["evaluations"] = int(len(ev["episode"])) if ev and "episode" in ev else 0
    out.update(last_success_by_direction(log, idx))
    out.update(worst_window_after(log, idx, out["forward_solved_episode"]))
    return out


#: train-phase episodes of each direction over which ``last100_success_*`` is taken
LAST_EPISODES = 100


def _direction_success(log: dict[str, np.ndarray], train_rows: np.ndarray):
    """``(name, success of that direction's train episodes, their train-episode numbers)`` per direction."""
    direction = np.asarray(log["direction"]).astype(str)[train_rows]
    success = np.asarray(log["success"]).astype(bool)[train_rows]
    for name, codes in (("forward", ("forward", "0")), ("backward", ("backward", "1"))):
        mine = np.isin(direction, codes)
        yield name, success[mine], np.flatnonzero(mine)


def worst_window_after(log: dict[str, np.ndarray], train_rows: np.ndarray,
                       solved_episode: int | None) -> dict[str, float | None]:
    """The collapse check: the lowest training success rate over any ``LAST_EPISODES`` consecutive
    train-phase episodes of each direction that finished after the forward boat was stably solved
    (``forward_solved_episode``; train episodes are numbered from 0 over both directions, as the
    evaluations count them): ``worst100_success_forward`` / ``worst100_success_backward``.
    ``None`` when the run was never stably solved or fewer than ``LAST_EPISODES`` episodes follow."""
    out: dict[str, float | None] = {"worst100_success_forward": None, "worst100_success_backward": None}
    if solved_episode is None or "success" not in log or "direction" not in log or not train_rows.size:
        return out
    for name, success, number in _direction_success(log, train_rows):
        after = success[number >= int(solved_episode)].astype(np.float64)
        if after.size >= LAST_EPISODES:
            window = np.convolve(after, np.ones(LAST_EPISODES), mode="valid") / LAST_EPISODES
            out[f"worst100_success_{name}"] = float(window.min())
    return out


def last_success_by_direction(log: dict[str, np.ndarray], train_rows: np.ndarray) -> dict[str, float | None]:
    """Success rate of the last ``LAST_EPISODES`` train-phase episodes of each search direction
    (``direction``: ``forward`` / ``backward``, or 0 / 1): ``last100_success_forward`` and
    ``last100_success_backward`` (``None`` without such episodes)."""
    out: dict[str, float | None] = {"last100_success_forward": None, "last100_success_backward": None}
    if "success" not in log or "direction" not in log or not train_rows.size:
        return out
    for name, success, _ in _direction_success(log, train_rows):
        if success.size:
            out[f"last100_success_{name}"] = float(success[-LAST_EPISODES:].mean())
    return out
