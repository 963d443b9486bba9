"""A map's track (a polyline, by default start -> goal) and points along it, for the generators
that place vessels (``traffic``) and vortices (``currents``) on the boat's way."""

from __future__ import annotations

import numpy as np

from usv_torchrl.scenario.schema import Scenario

#: Generated coordinates, speeds and radii are rounded to millimetres (files stay readable).
DECIMALS = 3


def rounded(x: float) -> float:
    return round(float(x), DECIMALS)


def track_of(scenario: Scenario, track=None) -> tuple[np.ndarray, float]:
    """``track`` (default ``[start, goal]``) as a ``[P, 2]`` array and its length (``ValueError``: no polyline)."""
    path = np.asarray(track if track is not None else [scenario.start, scenario.goal], dtype=float)
    if path.ndim != 2 or path.shape[1] != 2 or len(path) < 2:
        raise ValueError(f"track must be a list of >= 2 [x, y] points, got shape {path.shape}")
    return path, float(np.hypot(*np.diff(path, axis=0).T).sum())


def track_point(track: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
    """The point at arc length ``s`` along polyline ``track [P, 2]`` and the unit direction there."""
    seg = np.diff(track, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    ends = np.cumsum(lengths)
    i = min(int(np.searchsorted(ends, s, side="left")), len(seg) - 1)
    direction = seg[i] / lengths[i]
    return track[i] + (s - (ends[i] - lengths[i])) * direction, direction
