"""Routes: a map's shortest path on a grown map, and batched queries along it.

A route is the plan of the classical stack (``usv_torchrl.controllers.path_follower``) and the
guidance of the route-guided environment (``USVEnv(guidance="route")``): the shortest path of
``usv_torchrl.planning.shortest_path`` with every obstacle grown by a margin, so that cutting
corners while tracking it does not touch the real obstacle. Where the grown map closes a passage
the margin is halved until a plan exists.

:class:`Routes` stores the routes of many maps as padded tensors, both ways (start -> goal and
goal -> start), and answers per-boat queries in batched torch (no loop over boats): the point a
``lookahead`` further along the route than the boat's nearest point (the "carrot" of pure
pursuit), and the route length still to go.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache
from typing import Sequence

import numpy as np
import torch
from torch import nn

from usv_torchrl.planning.shortest_path import shortest_path
from usv_torchrl.scenario import NoPathError, Scenario

__all__ = ["Routes", "planned_path", "planned_paths"]


@lru_cache(maxsize=8192)
def planned_path(scenario: Scenario, margin: float = 0.4, min_margin: float = 0.05) -> np.ndarray:
    """``[P, 2]``: the shortest path start -> goal with obstacles grown by ``margin`` if possible.

    Cached per map (a training run's collectors, its evaluations and the tracker share the plans
    of a 2000-map pool, about 20 ms each). Treat the returned array as read-only.
    """
    m, path = float(margin), None
    while path is None:
        try:
            grown = dataclasses.replace(scenario, safety_radius=scenario.safety_radius + m) if m > 0 else scenario
            _, path = shortest_path(grown)
        except NoPathError:
            if m <= 0:
                raise
            m = m / 2 if m / 2 >= min_margin else 0.0
    out = np.asarray(path, dtype=np.float64)
    out.setflags(write=False)
    return out


def planned_paths(scenarios: Sequence[Scenario], margin: float = 0.4, min_margin: float = 0.05) -> list[np.ndarray]:
    """:func:`planned_path` of every map."""
    return [planned_path(sc, float(margin), float(min_margin)) for sc in scenarios]


def _pad(paths: Sequence[np.ndarray]) -> torch.Tensor:
    """``[M, P, 2]`` waypoints, shorter paths padded by repeating their last point."""
    p = max(max(len(x) for x in paths), 2)
    out = np.empty((len(paths), p, 2))
    for i, x in enumerate(paths):
        out[i, : len(x)] = x
        out[i, len(x):] = x[-1]
    return torch.as_tensor(out, dtype=torch.float32)


class Routes(nn.Module):
    """The routes of ``M`` maps, both directions, as ``[2, M, P, 2]`` padded waypoints.

    ``direction`` 0 follows a route start -> goal, 1 goal -> start (the backward search).
    """

    def __init__(self, paths: Sequence[np.ndarray]) -> None:
        super().__init__()
        if not paths:
            raise ValueError("Routes needs at least one path")
        forward = _pad(paths)
        backward = _pad([np.asarray(x)[::-1] for x in paths])
        self.register_buffer("waypoints", torch.stack((forward, backward)))
        seg = self.waypoints[:, :, 1:] - self.waypoints[:, :, :-1]
        self.register_buffer("_seg", seg)
        length = seg.norm(dim=-1)
        self.register_buffer("_cum", torch.cat((torch.zeros_like(length[..., :1]), length.cumsum(-1)), -1))

    @classmethod
    def plan(cls, scenarios: Sequence[Scenario], margin: float = 0.4) -> "Routes":
        """Plan every map (:func:`planned_paths`)."""
        return cls(planned_paths(scenarios, margin))

    @property
    def lengths(self) -> torch.Tensor:
        """``[M]``: the length of every route."""
        return self._cum[0, :, -1]

    def _nearest(self, position: torch.Tensor, map_index: torch.Tensor, direction: torch.Tensor):
        d, m = direction.reshape(-1), map_index.reshape(-1)
        a = self.waypoints[d, m, :-1]  # [N, S, 2] segment starts
        seg, cum = self._seg[d, m], self._cum[d, m]  # [N, S, 2], [N, S + 1]
        rel = position.unsqueeze(1) - a
        t = ((rel * seg).sum(-1) / (seg * seg).sum(-1).clamp_min(1e-12)).clamp(0.0, 1.0)
        gap = (rel - t.unsqueeze(-1) * seg).norm(dim=-1)
        j = gap.argmin(-1, keepdim=True)  # nearest segment
        s = cum.gather(1, j) + t.gather(1, j) * (cum.gather(1, j + 1) - cum.gather(1, j))
        return a, seg, cum, s

    def query(self, position: torch.Tensor, map_index: torch.Tensor, direction: torch.Tensor,
              lookahead: float) -> tuple[torch.Tensor, torch.Tensor]:
        """Per boat (all ``[N]`` / ``[N, 2]``): the point ``lookahead`` along its route past its
        nearest route point (the end of the route at most), and the route length from that
        nearest point to the end."""
        a, seg, cum, s = self._nearest(position, map_index, direction)
        remaining = (cum[:, -1:] - s).squeeze(-1)
        s = torch.minimum(s + lookahead, cum[:, -1:])
        k = (torch.searchsorted(cum.contiguous(), s.contiguous(), right=True) - 1).clamp(0, seg.shape[1] - 1)
        seg_len = (cum.gather(1, k + 1) - cum.gather(1, k)).clamp_min(1e-12)
        frac = ((s - cum.gather(1, k)) / seg_len).clamp(0.0, 1.0)
        start = a.gather(1, k.unsqueeze(-1).expand(-1, 1, 2)).squeeze(1)
        step = seg.gather(1, k.unsqueeze(-1).expand(-1, 1, 2)).squeeze(1)
        return start + frac * step, remaining

    def target_points(self, position: torch.Tensor, map_index: torch.Tensor, direction: torch.Tensor,
                      lookahead: float) -> torch.Tensor:
        """``[N, 2]``: the point ``lookahead`` along each boat's route past its nearest point."""
        return self.query(position, map_index, direction, lookahead)[0]
