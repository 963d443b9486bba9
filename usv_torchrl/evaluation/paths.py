"""Planned paths from greedy rollouts: the bidirectional join, path metrics, per-step series.

Pure numpy: no torch, so the report tools can use it on saved trajectories.

Conventions (see ``docs/metrics.md``):

* a path or trajectory is a float array ``[P, 2]`` of (x, y) positions in metres, in the order
  the boat visited them; ``points[0]`` is where it started;
* the *forward* boat starts at the scenario start and heads for the goal, the *backward* boat
  starts at the goal (``backward[0]`` is the goal) and heads for the start;
* angles are reported in degrees, lengths in metres;
* every metric dict is JSON-friendly: Python ``float``/``int``/``bool``/``str`` or ``None``, and a
  non-finite float (``inf`` when there is no obstacle, ``nan``) is written as ``None``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, NamedTuple, Sequence

import numpy as np

__all__ = [
    "JoinedPath",
    "HeadingSeries",
    "PATH_MODES",
    "bidirectional_path",
    "path_metrics",
    "path_clearance",
    "heading_series",
    "turning_angles",
    "segment_lengths",
    "json_float",
]

#: values of :attr:`JoinedPath.mode`
PATH_MODES = ("joined", "forward", "backward", "failed")

#: a segment shorter than this (m) has no direction: turning angles skip it
ZERO_LENGTH = 1e-9

#: largest spacing (m) of the samples taken along each segment by :func:`path_clearance`
CLEARANCE_SPACING = 0.05

# forward rows of the [T1, T2] distance matrix computed at a time (bounds memory, stops early)
_CHUNK = 1024


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------


def json_float(x) -> float | None:
    """``float(x)``, or ``None`` when ``x`` is ``None``, ``inf`` or ``nan`` (JSON has neither)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _as_points(points, name: str = "points", allow_empty: bool = False) -> np.ndarray:
    """``points`` (an array-like ``[P, 2]`` or anything with a ``.points`` attribute) as float64."""
    if hasattr(points, "points"):
        points = points.points
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim == 1 and arr.size == 0:
        arr = arr.reshape(0, 2)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape [P, 2], got {arr.shape}")
    if not allow_empty and arr.shape[0] == 0:
        raise ValueError(f"{name} must hold at least one point")
    return arr


def segment_lengths(points) -> np.ndarray:
    """Lengths ``[P - 1]`` of the segments of the polyline ``points [P, 2]``."""
    pts = _as_points(points)
    return np.linalg.norm(np.diff(pts, axis=0), axis=1)


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to ``(-pi, pi]``."""
    wrapped = np.mod(angle + np.pi, 2.0 * np.pi) - np.pi
    return np.where(wrapped == -np.pi, np.pi, wrapped)


def turning_angles(points) -> np.ndarray:
    """Signed turning angles (rad, ``(-pi, pi]``, counter-clockwise positive) of a polyline.

    One angle per pair of consecutive *non-zero-length* segments: segments shorter than
    :data:`ZERO_LENGTH` are dropped first, so a boat that stands still for a step does not
    produce a spurious turn. An empty array when fewer than two segments remain.
    """
    pts = _as_points(points)
    d = np.diff(pts, axis=0)
    d = d[np.linalg.norm(d, axis=1) > ZERO_LENGTH]
    if len(d) < 2:
        return np.zeros(0)
    theta = np.arctan2(d[:, 1], d[:, 0])
    return _wrap(np.diff(theta))


# ----------------------------------------------------------------------------------------------
# bidirectional join
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class JoinedPath:
    """The path planned from a forward and a backward greedy rollout.

    Attributes:
        points: ``[P, 2]`` the planned path, start first. Ends exactly at the goal unless
            ``mode == "failed"``.
        mode: ``"joined"`` (forward prefix + reversed backward prefix), ``"forward"`` (the
            forward trajectory reached the goal on its own), ``"backward"`` (the start, then the
            backward trajectory reversed: the backward boat reached the start on its own; chosen
            by ``greedy_evaluation`` when it is the shortest plan) or ``"failed"`` (no plan;
            ``points`` is the forward trajectory, for plotting).
        forward_index: index ``i`` of the last forward point used (``points[:i + 1]`` is
            ``forward[:i + 1]``); ``T1 - 1`` for ``"forward"`` and ``"failed"``.
        backward_index: index ``j`` of the backward point joined to ``forward[i]`` (the path
            continues with ``backward[j], backward[j - 1], ..., backward[0]``); ``None`` unless
            ``mode`` is ``"joined"`` or ``"backward"`` (then ``i = 0``, ``j = T2 - 1``).
        meet_distance: distance ``|forward[i] - backward[j]|`` of the join (the length of the
            connecting segment), ``None`` unless ``mode`` is ``"joined"`` or ``"backward"``.
    """

    points: np.ndarray
    mode: str
    forward_index: int | None
    backward_index: int | None
    meet_distance: float | None = None

    @property
    def success(self) -> bool:
        """``True`` when there is a plan (``mode != "failed"``)."""
        return self.mode != "failed"

    @property
    def length(self) -> float:
        """Length of :attr:`points` (m)."""
        return float(segment_lengths(self.points).sum()) if len(self.points) > 1 else 0.0

    def to_dict(self) -> dict:
        """JSON-friendly summary (the points as a list of ``[x, y]``)."""
        return {
            "mode": self.mode,
            "success": self.success,
            "forward_index": self.forward_index,
            "backward_index": self.backward_index,
            "meet_distance": json_float(self.meet_distance),
            "path_length": self.length,
            "points": self.points.tolist(),
        }


def _first_meet(forward: np.ndarray, backward: np.ndarray, meet_radius: float):
    """``(i, j, distance)`` of the first forward point within ``meet_radius`` of a backward point.

    ``i`` is the smallest forward index with some backward point at distance ``<= meet_radius``;
    among those backward points ``j`` is the nearest to ``forward[i]`` (ties: the smallest ``j``,
    i.e. the one nearest the goal along the backward trajectory). ``None`` if they never meet.
    Non-finite points (NaN padding) never meet anything.
    """
    if len(backward) == 0:
        return None
    for lo in range(0, len(forward), _CHUNK):
        block = forward[lo : lo + _CHUNK]
        dist = np.linalg.norm(block[:, None, :] - backward[None, :, :], axis=-1)  # [c, T2]
        within = dist <= meet_radius  # NaN compares False
        rows = np.flatnonzero(within.any(axis=1))
        if rows.size:
            r = int(rows[0])
            row = np.where(within[r], dist[r], np.inf)
            j = int(np.argmin(row))  # first minimum: smallest j on ties
            return lo + r, j, float(dist[r, j])
    return None


def bidirectional_path(
    forward,
    backward,
    goal: Sequence[float],
    meet_radius: float,
    forward_reached: bool,
    backward_reached: bool,
) -> JoinedPath:
    """Join a forward (start -> goal) and a backward (goal -> start) greedy trajectory.

    Args:
        forward: ``[T1, 2]`` positions of the forward boat, ``forward[0]`` the scenario start.
        backward: ``[T2, 2]`` positions of the backward boat, ``backward[0]`` the goal (the
            backward boat starts there). May be empty (``T2 == 0``).
        goal: the scenario goal ``(x, y)``.
        meet_radius: two trajectory points closer than or exactly at this distance (m) meet.
        forward_reached: the forward rollout ended in success (within ``goal_radius`` of the goal).
        backward_reached: the backward rollout ended in success (within ``goal_radius`` of the
            start).

    The rule, in order:

    1. **Joined.** Scan the forward points in order ``i = 0 .. T1-1`` and take the first ``i``
       such that some backward point lies within ``meet_radius`` (``<=``, point-to-point
       distances from a vectorised ``[T1, T2]`` distance matrix; points are ~1 m apart, so no
       segment-level test is needed). Among the backward points within the radius take the
       ``j`` *nearest in distance* to ``forward[i]`` (ties: the smallest ``j``). The path is
       ``forward[0..i]`` followed by ``backward[j], backward[j-1], ..., backward[0]``: it starts
       at the start and ends at the goal (``backward[0]``), and the connecting segment
       ``forward[i] -> backward[j]`` is at most ``meet_radius`` long. When the two points
       coincide exactly, ``backward[j]`` is dropped so the path has no zero-length segment.
       The meet can happen at ``i = 0``: when the backward boat came within ``meet_radius`` of
       the start (in particular when it reached the start and ``meet_radius >= goal_radius``)
       the plan is the start followed by the reversed backward trajectory. A meet counts
       whatever the two rollouts' outcomes: both prefixes are collision-free, since a collision
       ends a rollout and is at most its final point (``path_metrics(..., clearance_fn)`` checks
       the connecting segment).
    2. **Forward.** They never meet and ``forward_reached``: the forward trajectory followed by
       ``goal`` (the boat stops within ``goal_radius`` of the goal; appending the goal makes
       every plan end exactly there). The goal is not appended again when the last forward
       point already is the goal.
    3. **Backward only.** They never meet (possible only when ``meet_radius < goal_radius``),
       the forward boat failed and ``backward_reached``: mode ``"joined"`` with ``i = 0`` and
       ``j = T2 - 1``: the start followed by the whole reversed backward trajectory.
    4. **Failed.** Otherwise: mode ``"failed"``, ``points`` is the forward trajectory.
    """
    fwd = _as_points(forward, "forward")
    bwd = _as_points(backward, "backward", allow_empty=True)
    goal_pt = np.asarray(goal, dtype=np.float64).reshape(2)
    if not meet_radius >= 0.0:
        raise ValueError(f"meet_radius must be >= 0, got {meet_radius}")

    def joined(i: int, j: int, dist: float) -> JoinedPath:
        tail = bwd[j::-1]
        if dist == 0.0:
            tail = tail[1:]
        pts = np.concatenate([fwd[: i + 1], tail], axis=0)
        return JoinedPath(pts, "joined", i, j, dist)

    meet = _first_meet(fwd, bwd, float(meet_radius))
    if meet is not None:
        return joined(*meet)
    if forward_reached:
        pts = fwd if np.array_equal(fwd[-1], goal_pt) else np.concatenate([fwd, goal_pt[None]])
        return JoinedPath(pts, "forward", len(fwd) - 1, None)
    if backward_reached and len(bwd) > 0:
        j = len(bwd) - 1
        return joined(0, j, float(np.linalg.norm(fwd[0] - bwd[j])))
    return JoinedPath(fwd.copy(), "failed", len(fwd) - 1, None)


# ----------------------------------------------------------------------------------------------
# metrics
# ----------------------------------------------------------------------------------------------


def path_clearance(
    points, clearance_fn: Callable[[np.ndarray], np.ndarray], spacing: float = CLEARANCE_SPACING
) -> float:
    """Smallest clearance along the polyline: over its points and along its segments.

    Each segment is sampled uniformly, both ends included, with ``ceil(length / spacing)``
    intervals (so the sample spacing is at most ``spacing``); ``clearance_fn`` maps ``[M, 2]``
    points to ``[M]`` clearances (m, negative inside an obstacle) and is called once.
    Returns ``inf`` when ``clearance_fn`` does (no obstacle).
    """
    pts = _as_points(points)
    if not spacing > 0.0:
        raise ValueError(f"spacing must be > 0, got {spacing}")
    samples = [pts]
    if len(pts) > 1:
        a, b = pts[:-1], pts[1:]
        lengths = np.linalg.norm(b - a, axis=1)
        n = np.maximum(np.ceil(lengths / spacing).astype(np.int64), 1)  # intervals per segment
        seg = np.repeat(np.arange(len(a)), n - 1)  # interior samples only: ends are in pts
        if seg.size:
            offsets = np.concatenate([[0], np.cumsum(n - 1)[:-1]])
            k = np.arange(seg.size) - np.repeat(offsets, n - 1) + 1  # 1 .. n-1 within a segment
            t = (k / n[seg])[:, None]
            samples.append(a[seg] + t * (b[seg] - a[seg]))
    allpts = np.concatenate(samples, axis=0)
    clearance = np.asarray(clearance_fn(allpts), dtype=np.float64).reshape(-1)
    if clearance.shape[0] != allpts.shape[0]:
        raise ValueError(
            f"clearance_fn returned {clearance.shape[0]} values for {allpts.shape[0]} points"
        )
    return float(np.min(clearance))


def _single_path_metrics(pts, reference_length, clearance_fn, heading_changes) -> dict:
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    length = float(seg.sum())
    steps = int(len(seg))
    ref = float(reference_length)
    turns = np.degrees(np.abs(turning_angles(pts)))
    out: dict = {
        "path_length": length,
        "reference_length": json_float(ref),
        "path_ratio": json_float(length / ref) if math.isfinite(ref) and ref > 0 else None,
        "steps": steps,
        "mean_forward_distance": length / steps if steps else None,
        "mean_heading_change_deg": float(turns.mean()) if turns.size else 0.0,
        "max_heading_change_deg": float(turns.max()) if turns.size else 0.0,
        "total_heading_change_deg": float(turns.sum()),
    }
    if clearance_fn is not None:
        mc = path_clearance(pts, clearance_fn)
        out["min_clearance"] = json_float(mc)
        out["collision_free"] = bool(mc > 0.0)
    if heading_changes is not None:
        hc = np.degrees(np.abs(np.asarray(heading_changes, dtype=np.float64).reshape(-1)))
        out["boat_mean_heading_change_deg"] = float(hc.mean()) if hc.size else 0.0
        out["boat_max_heading_change_deg"] = float(hc.max()) if hc.size else 0.0
    return out


def path_metrics(
    points,
    reference_length: float,
    clearance_fn: Callable[[np.ndarray], np.ndarray] | None = None,
    heading_changes=None,
    forward_points=None,
    forward_heading_changes=None,
) -> dict:
    """Metrics of a planned path (definitions in ``docs/metrics.md``).

    Args:
        points: ``[P, 2]`` the path (or a :class:`JoinedPath`).
        reference_length: length of the reference path (``shortest_path(scenario)[0]``), m.
        clearance_fn: optional ``[M, 2] -> [M]`` clearance to the nearest (inflated) obstacle
            surface; adds ``min_clearance`` (over points *and* segments, see
            :func:`path_clearance`) and ``collision_free`` (``min_clearance > 0``).
        heading_changes: optional per-step *boat* heading changes (rad, signed; the env's
            ``heading_change`` key) along the path; adds ``boat_mean_heading_change_deg`` and
            ``boat_max_heading_change_deg`` (of their absolute values).
        forward_points: optional forward-only trajectory; the same metrics computed on it are
            added with the prefix ``forward_`` (e.g. ``forward_path_length``).
        forward_heading_changes: per-step boat heading changes of the forward trajectory.

    Keys: ``path_length``, ``reference_length``, ``path_ratio`` (``path_length /
    reference_length``; ``None`` if the reference is not a positive finite number), ``steps``
    (``P - 1``), ``mean_forward_distance`` (mean segment length; ``None`` when ``P == 1``),
    ``mean_heading_change_deg`` / ``max_heading_change_deg`` / ``total_heading_change_deg``
    (mean / max / sum of the absolute turning angles of the polyline, zero-length segments
    skipped, ``0.0`` when there is no turn), plus the optional keys above. ``inf``/``nan`` values
    are written as ``None``.
    """
    pts = _as_points(points)
    out = _single_path_metrics(pts, reference_length, clearance_fn, heading_changes)
    if forward_points is not None:
        fwd = _as_points(forward_points, "forward_points")
        sub = _single_path_metrics(fwd, reference_length, clearance_fn, forward_heading_changes)
        out.update({f"forward_{k}": v for k, v in sub.items() if k != "reference_length"})
    return out


class HeadingSeries(NamedTuple):
    """Per-step series of a path: ``steering_deg [P-1]`` and ``forward_distance [P-1]`` (m)."""

    steering_deg: np.ndarray
    forward_distance: np.ndarray


def heading_series(points, initial_heading: float | None = None) -> HeadingSeries:
    """Per-step steering angle (deg) and forward distance (m) of the polyline ``points [P, 2]``.

    Step ``k`` (``k = 0 .. P-2``) moves from ``points[k]`` to ``points[k+1]``; its forward
    distance is the segment length and its steering angle is the signed change (deg,
    ``(-180, 180]``, counter-clockwise positive) from the previous direction of travel to this
    segment's direction. The previous direction of step 0 is ``initial_heading`` (rad) when
    given, otherwise step 0 has steering 0. A zero-length segment keeps the previous direction
    (steering 0), and the next moving segment is measured from the last real direction, so the
    absolute values of the non-zero steering entries after the first move are exactly the
    turning angles used by :func:`path_metrics`.
    """
    pts = _as_points(points)
    d = np.diff(pts, axis=0)
    dist = np.linalg.norm(d, axis=1)
    steering = np.zeros(len(d))
    prev = None if initial_heading is None else float(initial_heading)
    for k in range(len(d)):  # P is a few hundred: a loop is clear and cheap
        if dist[k] <= ZERO_LENGTH:
            continue
        theta = math.atan2(d[k, 1], d[k, 0])
        if prev is not None:
            steering[k] = float(_wrap(np.asarray(theta - prev)))
        prev = theta
    return HeadingSeries(np.degrees(steering), dist)
