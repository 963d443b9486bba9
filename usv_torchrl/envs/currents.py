"""The water's velocity field (uniform drift + Rankine vortices), batched over boats and maps.

A current carries the boat: the kinematics (``usv_torchrl.envs.kinematics.integrate``) adds the
velocity at the boat's position times ``dt`` to the displacement through the water. The field of
one Rankine vortex of circulation ``strength`` (Gamma) and core ``radius`` R at distance r from its
centre is tangential (counter-clockwise for Gamma > 0) with speed

    Gamma r / (2 pi R^2)   for r <  R   (solid-body rotation inside the core)
    Gamma / (2 pi r)       for r >= R   (the free vortex outside),

continuous at r = R and 0 at the centre; the vortices and the drift add up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import torch

from usv_torchrl.envs.geometry import dot2
from usv_torchrl.scenario import Scenario


def rankine_velocity(
    position: torch.Tensor, center: torch.Tensor, strength: torch.Tensor, radius: torch.Tensor
) -> torch.Tensor:
    """Velocity ``[..., 2]`` at ``position [..., 2]`` of the vortices ``center [..., C, 2]``,
    ``strength [..., C]``, ``radius [..., C]`` (broadcast over the leading dims), summed over C.

    A padding vortex has strength 0 (and any radius > 0): it adds nothing.
    """
    offset = position.unsqueeze(-2) - center  # [..., C, 2]
    r2 = dot2(offset, offset)
    # speed / r, so that the tangential velocity is (speed / r) * (-dy, dx) with no division by r at the centre
    per_r = strength / (2.0 * math.pi) / torch.maximum(r2, radius * radius)
    tangent = torch.stack((-offset[..., 1], offset[..., 0]), dim=-1)
    return (per_r.unsqueeze(-1) * tangent).sum(-2)


@dataclass
class CurrentTensors:
    """The current of every map (pool rows), padded to the most vortices of one map."""

    uniform: torch.Tensor  # [M, 2]
    vortex_center: torch.Tensor  # [M, C, 2]
    vortex_strength: torch.Tensor  # [M, C], 0 for padding
    vortex_radius: torch.Tensor  # [M, C], 1 for padding

    @classmethod
    def from_scenarios(cls, scenarios: Sequence[Scenario], device: torch.device | str = "cpu") -> CurrentTensors | None:
        """The maps' currents, or None when no map has one (the kinematics then add nothing)."""
        if all(s.current is None for s in scenarios):
            return None
        c = max((len(s.current.vortices) for s in scenarios if s.current is not None), default=0)
        m = len(scenarios)
        uniform = torch.zeros(m, 2)
        center = torch.zeros(m, c, 2)
        strength = torch.zeros(m, c)
        radius = torch.ones(m, c)
        for i, s in enumerate(scenarios):
            if s.current is None:
                continue
            uniform[i] = torch.tensor(s.current.uniform)
            for j, v in enumerate(s.current.vortices):
                center[i, j] = torch.tensor(v.center)
                strength[i, j], radius[i, j] = v.strength, v.radius
        return cls(uniform.to(device), center.to(device), strength.to(device), radius.to(device))

    def velocity(self, position: torch.Tensor, map_index: torch.Tensor) -> torch.Tensor:
        """The current ``[N, 2]`` (m/s) at ``position [N, 2]`` of boats on maps ``map_index [N]``."""
        v = self.uniform[map_index]
        if self.vortex_strength.shape[1]:
            v = v + rankine_velocity(position, self.vortex_center[map_index], self.vortex_strength[map_index],
                                     self.vortex_radius[map_index])
        return v
