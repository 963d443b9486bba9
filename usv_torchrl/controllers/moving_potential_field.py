"""The potential field with moving obstacles (``checkpoint=apf_moving``).

:class:`MovingPotentialFieldPolicy` is :class:`~usv_torchrl.controllers.PotentialFieldPolicy`
(same attraction, obstacle and edge repulsion, steering and speed law) plus one repulsion per
valid vessel slot of the observation, computed from the vessel's *predicted* position rather
than its present one, as in the velocity-aware fields of Ge & Cui (2002, "Dynamic motion
planning for mobile robots using potential field method") and their COLREG variants for ships:

* prediction: with the slot's relative position ``r`` and relative velocity ``w`` held, the
  closest approach comes after ``tcpa``; the field looks at the relative position at
  ``tau = min(tcpa, vessel_horizon)``, ``r_tau = r + w tau``, and its clearance
  ``d = |r_tau| - reach`` (``reach``: hull + the map's safety radius, from the slot's CPA);
* magnitude: the Khatib law ``vessel_gain * (1/d - 1/d0) / d^2`` for ``d < d0 =
  vessel_influence`` (``d`` clamped to ``min_vessel_clearance``), capped at ``max_repulsion``
  and scaled by the urgency ``1 - tau / vessel_horizon`` (a far-off CPA pushes gently; a vessel
  already past its CPA, ``tcpa = 0``, pushes as a present obstacle);
* direction: away from ``r_tau`` (so the boat steers off the point where the two would meet,
  not off where the vessel is now); with ``colregs`` (the default), straight to starboard while
  the boat must give way (rule 15 crossing or rule 14 head-on, classified from the slot) with
  the CPA ahead inside the horizon. On a collision course ``r_tau`` is near zero and its
  direction arbitrary, so without the COLREG rule the side is chance.

What it knows: the observation (obstacle and vessel slots, the goal features: with
``guidance="route"`` they point along the planned route, as for ``apf_route``).
"""

from __future__ import annotations

import torch

from usv_torchrl.controllers.observation import observation_size, vessel_slots
from usv_torchrl.controllers.potential_field import PotentialFieldPolicy
from usv_torchrl.envs.colregs import Encounter
from usv_torchrl.envs.kinematics import KinematicLimits
from usv_torchrl.envs.usv_env import USVEnv

__all__ = ["MovingPotentialFieldPolicy"]

_EPS = 1e-6


class MovingPotentialFieldPolicy(PotentialFieldPolicy):
    """APF over ``"observation" [*B, 15 + 4k + 7 k_vessels (+ 2)]`` with vessels as predicted repulsors.

    Args (beyond :class:`PotentialFieldPolicy`'s, which it passes on):
        k_vessels: the env's vessel slots.
        observe_current: whether the observation ends with the flow sensor (not used).
        vessel_gain, vessel_influence: the Khatib gain and ``d0`` (m) of a vessel's repulsion.
        vessel_horizon: how far ahead (s) the field predicts the vessels.
        colregs: push a vessel the boat must give way to straight to starboard (False: away only).
        min_vessel_clearance: the clamp of the predicted clearance (m).
    """

    VESSEL_GAIN_NAMES = ("vessel_gain", "vessel_influence", "vessel_horizon", "colregs", "min_vessel_clearance")

    def __init__(
        self, k: int, k_vessels: int, obs_scale: float = 10.0, limits: KinematicLimits | None = None, *,
        observe_current: bool = False, vessel_gain: float = 1.0, vessel_influence: float = 2.0,
        vessel_horizon: float = 8.0, colregs: bool = True, min_vessel_clearance: float = 0.05,
        **gains: float,
    ) -> None:
        super().__init__(k, obs_scale, limits, **gains)
        if not (isinstance(k_vessels, int) and not isinstance(k_vessels, bool) and k_vessels >= 0):
            raise ValueError(f"k_vessels must be a non-negative int, got {k_vessels!r}")
        for name, value in (("vessel_influence", vessel_influence), ("vessel_horizon", vessel_horizon),
                            ("min_vessel_clearance", min_vessel_clearance)):
            if not value > 0:
                raise ValueError(f"{name} must be > 0, got {value!r}")
        if not vessel_gain >= 0:
            raise ValueError(f"vessel_gain must be >= 0, got {vessel_gain!r}")
        self.k_vessels = k_vessels
        self.observe_current = bool(observe_current)
        self.vessel_gain, self.vessel_influence = float(vessel_gain), float(vessel_influence)
        self.vessel_horizon, self.colregs = float(vessel_horizon), bool(colregs)
        self.min_vessel_clearance = float(min_vessel_clearance)

    @classmethod
    def from_env(cls, env: USVEnv, **gains: float) -> "MovingPotentialFieldPolicy":
        return cls(env.k, env.k_vessels, env.config.obs_scale, env.limits,
                   observe_current=env.config.observe_current, **gains).to(env.device)

    @property
    def observation_dim(self) -> int:
        return observation_size(self.k, self.k_vessels, self.observe_current)

    def gains(self) -> dict[str, float]:
        return {**super().gains(), **{n: getattr(self, n) for n in self.VESSEL_GAIN_NAMES}}

    def vessel_force(self, obs: torch.Tensor) -> torch.Tensor:
        """``[*B, 2]``: the summed repulsion of the vessel slots, boat frame (module docstring)."""
        if self.k_vessels == 0:
            return torch.zeros_like(obs[..., :2])
        ves = vessel_slots(obs, self.k, self.k_vessels, self.obs_scale, self.limits.max_speed)
        tau = ves.tcpa.clamp(max=self.vessel_horizon)
        predicted = ves.offset + ves.relative_velocity * tau.unsqueeze(-1)
        norm = predicted.norm(dim=-1)
        d = (norm - ves.reach).clamp_min(self.min_vessel_clearance)
        d0 = self.vessel_influence
        urgency = 1.0 - tau / self.vessel_horizon
        mag = (self.vessel_gain * (1.0 / d - 1.0 / d0) / d.square()).clamp(max=self.max_repulsion) * urgency
        mag = torch.where(ves.valid & (d < d0), mag, 0.0)
        starboard = torch.zeros_like(predicted)
        starboard[..., 1] = -1.0
        away = torch.where((norm > _EPS).unsqueeze(-1), -predicted / norm.clamp_min(_EPS).unsqueeze(-1), starboard)
        push = away
        if self.colregs:
            roles = ves.roles(obs[..., 0] * self.limits.max_speed)
            give_way = (roles == int(Encounter.HEAD_ON)) | (roles == int(Encounter.CROSSING_GIVE_WAY))
            give_way = give_way & (ves.tcpa > 0) & (ves.tcpa < self.vessel_horizon)
            push = torch.where(give_way.unsqueeze(-1), starboard, away)
        return (mag.unsqueeze(-1) * push).sum(-2)

    def _extra_force(self, obs: torch.Tensor, force: torch.Tensor) -> torch.Tensor:
        return force + self.vessel_force(obs)
