"""Reading ``USVEnv``'s observation back into metres and m/s, for the classical controllers.

The layout is ``OBSERVATION_FIELDS`` (15), then ``k`` x ``OBSTACLE_FIELDS`` (4), then
``k_vessels`` x ``VESSEL_FIELDS`` (7), then the flow sensor if on (``usv_torchrl.envs.usv_env``).
Everything is in the boat's frame (x forward, y to port). A vessel slot carries no hull radius,
but its CPA clearance does (``dcpa - reach``, with ``reach`` the hull radius plus the map's
safety radius), so :func:`vessel_slots` recovers ``reach`` from the slot's own CPA.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from usv_torchrl.envs.colregs import classify_encounter
from usv_torchrl.envs.usv_env import CURRENT_FIELDS, OBSERVATION_FIELDS, OBSTACLE_FIELDS, VESSEL_FIELDS
from usv_torchrl.envs.vessels import closest_approach

__all__ = ["VesselSlots", "flow_sensor", "observation_size", "vessel_slots"]

_N_OWN, _N_OBS, _N_VES = len(OBSERVATION_FIELDS), len(OBSTACLE_FIELDS), len(VESSEL_FIELDS)


def observation_size(k: int, k_vessels: int, observe_current: bool = False) -> int:
    """The observation width for ``k`` obstacle and ``k_vessels`` vessel slots."""
    return _N_OWN + _N_OBS * k + _N_VES * k_vessels + 2 * bool(observe_current)


@dataclass
class VesselSlots:
    """The vessel slots of a batch of observations, in the boat frame (``[*B, K, ...]``)."""

    offset: torch.Tensor  # [*B, K, 2] the vessel's centre minus the boat's (m)
    relative_velocity: torch.Tensor  # [*B, K, 2] the vessel's velocity minus the boat's, over ground (m/s)
    reach: torch.Tensor  # [*B, K] how close the boat's centre may come to the vessel's (hull + safety radius)
    dcpa: torch.Tensor  # [*B, K] centre distance at the closest point of approach, velocities held
    tcpa: torch.Tensor  # [*B, K] time to it (s, >= 0)
    valid: torch.Tensor  # [*B, K] bool

    def velocity(self, own_speed: torch.Tensor) -> torch.Tensor:
        """``[*B, K, 2]``: the vessels' velocities relative to the water the boat moves through.

        The boat's velocity over ground is ``(speed, 0)`` plus the current; the current is the
        same for every candidate command, so velocity obstacles built from this are exact in a
        current too (it cancels in the relative velocity)."""
        own = torch.stack((own_speed, torch.zeros_like(own_speed)), -1).unsqueeze(-2)
        return self.relative_velocity + own

    def roles(self, own_speed: torch.Tensor) -> torch.Tensor:
        """``[*B, K]``: the boat's role in each encounter (``Encounter`` values; rules 13-15)."""
        v = self.velocity(own_speed)
        bearing = torch.rad2deg(torch.atan2(self.offset[..., 1], self.offset[..., 0]))
        course = torch.rad2deg(torch.atan2(v[..., 1], v[..., 0]))  # own course is 0 in the boat frame
        return classify_encounter(bearing, course)


def vessel_slots(obs: torch.Tensor, k: int, k_vessels: int, obs_scale: float, max_speed: float) -> VesselSlots:
    """The ``k_vessels`` vessel slots of ``obs [*B, D]`` (``k`` obstacle slots before them)."""
    start = _N_OWN + _N_OBS * k
    block = obs[..., start: start + _N_VES * k_vessels].unflatten(-1, (k_vessels, _N_VES))
    offset = block[..., 0:2] * obs_scale
    relative_velocity = block[..., 2:4] * max_speed
    valid = block[..., 6] > 0.5
    dcpa, tcpa = closest_approach(offset, relative_velocity)
    reach = torch.where(valid, dcpa - block[..., 4] * obs_scale, 0.0)
    return VesselSlots(offset, relative_velocity, reach, dcpa, tcpa, valid)


def flow_sensor(obs: torch.Tensor, max_speed: float) -> torch.Tensor:
    """``[*B, 2]``: the current at the boat in its frame (m/s), from an observation that ends with the
    flow sensor (``observe_current``: ``CURRENT_FIELDS``, the layout's last features)."""
    return obs[..., -len(CURRENT_FIELDS):] * max_speed
