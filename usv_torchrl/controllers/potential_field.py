"""Artificial potential field (APF) baseline: a classical reactive planner as a TorchRL policy.

:class:`PotentialFieldPolicy` reads the very observation the RL actor sees (``USVEnv``'s
``"observation"``, see ``OBSERVATION_FIELDS`` / ``OBSTACLE_FIELDS``) and writes an ``"action"``
in ``[-1, 1]^2``, so every piece of evaluation code that runs a trained actor runs it unchanged.
It is stateless and fully batched (any leading batch shape, any ``k``, including ``k = 0``).

One step, all in the boat's frame (x forward, y to port):

1. Force. An attractive unit pull toward the goal (``attractive_gain``), plus a Khatib
   repulsion ``gain * (1/d - 1/d0) / d^2`` pushing away from each valid obstacle slot within
   ``influence_distance`` (``d``: its clearance) and from each of the four edges of the water
   within ``edge_influence_distance``, plus a tangential share of each repulsion
   (``tangential_gain``), to slide around obstacles instead of stalling in front of them (the
   cheap local-minimum escape). The tangent points to the side of ``goal direction +
   side_heading_bias * heading``: mostly the way the boat already turns, so it does not
   dither between the two sides of an obstacle dead ahead.
2. Heading. The desired heading is ``atan2`` of the total force; its body-frame angle *is*
   the heading error ``e``.
3. Steering. The action commands angular *acceleration*, so the controller is PD on the
   heading: ``a_omega = (heading_gain * e / dt - damping_gain * omega) / (max_ang_acc * dt)``.
   With both gains 1 the next angular velocity is exactly ``e / dt`` (dead-beat); the damping
   term is what keeps the second-order model from overshooting and oscillating.
4. Propulsion. A target speed ``max_speed * cos(e)^+ * ramp(clearance ahead)`` (slow to turn,
   slow near obstacles: a slower boat has a tighter turning circle), reached by a dead-beat
   forward acceleration. The environment still clips the speed to ``[min_speed, max_speed]``.

Both actions are clamped to ``[-1, 1]``. Known failure mode: like every APF it can settle into
a local minimum (a concave pocket, or a gap whose two sides cancel the pull); the tangential
term only helps with the simple cases. See ``docs/baselines.md``.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from usv_torchrl.envs.kinematics import KinematicLimits
from usv_torchrl.envs.usv_env import OBSERVATION_FIELDS, OBSTACLE_FIELDS, USVEnv, USVEnvConfig

__all__ = ["PotentialFieldPolicy", "ROUTE_GUIDED_GAINS"]

#: Gains for the route-guided observation (``USVEnv(guidance="route")``: the goal features point
#: 1.5 m along the planned route, which already keeps clear of the obstacles, so the repulsion is
#: weaker and shorter-ranged). Picked from a 3 x 3 x 2 grid over repulsive gain, influence
#: distance and tangential gain on 400 generated maps of seed 7, not the evaluation seed
#: (docs/baselines.md); the prior of ``+experiment=generalist``.
ROUTE_GUIDED_GAINS = {"repulsive_gain": 0.2, "influence_distance": 1.0}

_N_OWN = len(OBSERVATION_FIELDS)
_N_OBS = len(OBSTACLE_FIELDS)
_EPS = 1e-6


class PotentialFieldPolicy(TensorDictModuleBase):
    """Batched APF controller: ``"observation" [*B, 15 + 4k]`` -> ``"action" [*B, 2]`` in ``[-1, 1]``.

    The defaults are the gains tuned on random 20 x 20 maps (``benchmarks/apf_random_maps.py``,
    ``docs/baselines.md``). Only the direction of the total force is used, so the gains count
    relative to ``attractive_gain`` (1 by convention).

    Args:
        k: obstacle slots in the observation (the env's ``k_nearest``; ``env.k``).
        obs_scale: the env's ``obs_scale`` (distances in the observation are divided by it).
        limits: the env's kinematic limits (default: those of ``USVEnvConfig()``).
        attractive_gain: magnitude of the (constant, unit-direction) pull toward the goal.
        repulsive_gain: Khatib gain of the obstacle repulsion ``gain * (1/d - 1/d0) / d^2``.
        influence_distance: ``d0`` of the obstacles: farther than this (clearance, m), no push.
        edge_gain: Khatib gain of the repulsion from the edges of the water.
        edge_influence_distance: ``d0`` of the edges (m). Keep it below the goal's distance to
            the edges (1 m on the generated maps), or the edges push the boat off the goal.
        tangential_gain: share of each repulsion added along the obstacle's tangent, so the
            boat slides around an obstacle instead of stalling in front of it; 0 is plain APF.
        side_heading_bias: which way that tangent points: toward ``goal direction +
            side_heading_bias * current heading``. 0 picks the goal's side; a large value
            keeps turning the way the boat already points (hysteresis: no dithering between
            the two sides of an obstacle dead ahead).
        rear_weight: weight of the repulsion from what lies behind the beam (1 is plain APF;
            the boat cannot reverse, so what lies behind matters less).
        heading_gain, damping_gain: the PD gains of the steering (1, 1 is dead-beat).
        slow_distance, stop_distance: the target speed ramps from ``max_speed`` at a clearance
            ahead of ``slow_distance`` down to ``min_speed_fraction * max_speed`` at
            ``stop_distance``.
        min_speed_fraction: the lowest target speed, as a fraction of ``max_speed``.
        max_repulsion: cap on the magnitude of one repulsion (keeps ``1/d^3`` finite).
    """

    in_keys = ["observation"]
    out_keys = ["action"]

    #: The tunable keyword arguments of the constructor, in order.
    GAIN_NAMES = (
        "attractive_gain", "repulsive_gain", "influence_distance", "edge_gain", "edge_influence_distance",
        "tangential_gain", "side_heading_bias", "rear_weight", "heading_gain", "damping_gain",
        "slow_distance", "stop_distance", "min_speed_fraction", "max_repulsion",
    )

    def __init__(
        self,
        k: int,
        obs_scale: float = 10.0,
        limits: KinematicLimits | None = None,
        *,
        attractive_gain: float = 1.0,
        repulsive_gain: float = 0.75,
        influence_distance: float = 1.6,
        edge_gain: float = 0.8,
        edge_influence_distance: float = 0.9,
        tangential_gain: float = 3.4,
        side_heading_bias: float = 3.75,
        rear_weight: float = 0.2,
        heading_gain: float = 0.8,
        damping_gain: float = 1.4,
        slow_distance: float = 1.7,
        stop_distance: float = 0.9,
        min_speed_fraction: float = 0.2,
        max_repulsion: float = 1e3,
    ) -> None:
        super().__init__()
        if not (isinstance(k, int) and not isinstance(k, bool) and k >= 0):
            raise ValueError(f"k must be a non-negative int, got {k!r}")
        if not obs_scale > 0:
            raise ValueError(f"obs_scale must be > 0, got {obs_scale!r}")
        if not (influence_distance > 0 and edge_influence_distance > 0):
            raise ValueError("influence_distance and edge_influence_distance must be > 0")
        if not slow_distance > stop_distance:
            raise ValueError(f"slow_distance ({slow_distance}) must exceed stop_distance ({stop_distance})")
        if not 0.0 <= min_speed_fraction <= 1.0:
            raise ValueError(f"min_speed_fraction must lie in [0, 1], got {min_speed_fraction!r}")
        self.k = k
        self.obs_scale = float(obs_scale)
        self.limits = limits if limits is not None else USVEnvConfig().kinematics
        self.attractive_gain = float(attractive_gain)
        self.repulsive_gain = float(repulsive_gain)
        self.influence_distance = float(influence_distance)
        self.edge_gain = float(edge_gain)
        self.edge_influence_distance = float(edge_influence_distance)
        self.tangential_gain = float(tangential_gain)
        self.side_heading_bias = float(side_heading_bias)
        self.rear_weight = float(rear_weight)
        self.heading_gain = float(heading_gain)
        self.damping_gain = float(damping_gain)
        self.slow_distance = float(slow_distance)
        self.stop_distance = float(stop_distance)
        self.min_speed_fraction = float(min_speed_fraction)
        self.max_repulsion = float(max_repulsion)
        # Per-repulsor constants: the k obstacle slots, then the 4 edges (one code path for both).
        self.register_buffer(
            "_gain", torch.tensor([self.repulsive_gain] * k + [self.edge_gain] * 4), persistent=False
        )
        self.register_buffer(
            "_d0", torch.tensor([self.influence_distance] * k + [self.edge_influence_distance] * 4), persistent=False
        )

    @classmethod
    def from_env(cls, env: USVEnv, **gains: float) -> "PotentialFieldPolicy":
        """A policy matching ``env``'s observation layout (``env.k``, ``obs_scale``) and limits."""
        return cls(env.k, env.config.obs_scale, env.limits, **gains).to(env.device)

    @property
    def observation_dim(self) -> int:
        return _N_OWN + _N_OBS * self.k

    def gains(self) -> dict[str, float]:
        """The tunable parameters, as keyword arguments of the constructor."""
        return {n: getattr(self, n) for n in self.GAIN_NAMES}

    def actions(self, obs: torch.Tensor) -> torch.Tensor:
        """The action ``[*B, 2]`` (steering, propulsion) for observations ``[*B, 15 + 4k]``."""
        if obs.shape[-1] != self.observation_dim:
            raise ValueError(
                f"observation has {obs.shape[-1]} features, expected {self.observation_dim} (k={self.k})"
            )
        s = self.obs_scale
        lim = self.limits
        speed_frac, omega_frac = obs[..., 0], obs[..., 1]
        goal = obs[..., 2:4] * s
        edges = obs[..., 7:15].unflatten(-1, (4, 2)) * s  # offsets to the 4 edges, body frame
        slots = obs[..., _N_OWN: _N_OWN + _N_OBS * self.k].unflatten(-1, (self.k, _N_OBS))
        # Repulsors: the k obstacle slots (nearest surface point, clearance, valid) and the edges.
        off = torch.cat((slots[..., :2] * s, edges), dim=-2)  # [*B, k+4, 2] boat -> nearest point
        dist = torch.cat((slots[..., 2] * s, edges.norm(dim=-1)), dim=-1)  # [*B, k+4]
        valid = torch.cat((slots[..., 3] > 0.5, torch.ones_like(edges[..., 0], dtype=torch.bool)), dim=-1)

        goal_dir = goal / goal.norm(dim=-1, keepdim=True).clamp_min(_EPS)
        away = -off / off.norm(dim=-1, keepdim=True).clamp_min(_EPS)
        d = dist.clamp_min(_EPS)
        d0, gain = self._d0.to(obs.dtype), self._gain.to(obs.dtype)
        near = valid & (d < d0)
        mag = (gain * (1.0 / d - 1.0 / d0) / d.square()).clamp(max=self.max_repulsion)
        ahead = off[..., 0] >= 0  # the surface point lies ahead of the beam
        mag = torch.where(near, mag * torch.where(ahead, 1.0, self.rear_weight), 0.0)
        # Tangent of each repulsor (a push along the obstacle's surface, so the boat goes round
        # it rather than stalls in front of it), on the side of goal + bias * heading.
        tangent = torch.stack((-away[..., 1], away[..., 0]), dim=-1)
        ref = goal_dir.clone()
        ref[..., 0] += self.side_heading_bias  # the heading is the body x axis
        side = torch.where((tangent * ref.unsqueeze(-2)).sum(-1, keepdim=True) >= 0, 1.0, -1.0)
        push = away + self.tangential_gain * side * tangent
        force = self.attractive_gain * goal_dir + (mag.unsqueeze(-1) * push).sum(-2)
        force = self._extra_force(obs, force)
        error = torch.atan2(force[..., 1], force[..., 0])  # desired heading, body frame

        # PD on the heading, in units of the angular acceleration limit.
        omega = omega_frac * lim.max_angular_velocity
        steer = ((self.heading_gain * error / lim.dt - self.damping_gain * omega)
                 / (lim.max_angular_acceleration * lim.dt))

        # Target speed: slow while turning and near what lies ahead (tighter turning circle).
        align = error.cos().clamp_min(0.0)
        ahead_dist = torch.where(valid & (ahead | (dist < self.stop_distance)), dist, math.inf).amin(-1)
        ramp = ((ahead_dist - self.stop_distance) / (self.slow_distance - self.stop_distance)).clamp(0.0, 1.0)
        floor = self.min_speed_fraction
        target = lim.max_speed * (floor + (1.0 - floor) * align * ramp)
        throttle = (target - speed_frac * lim.max_speed) / (lim.max_acceleration * lim.dt)
        return torch.stack((steer, throttle), dim=-1).clamp(-1.0, 1.0)

    def _extra_force(self, obs: torch.Tensor, force: torch.Tensor) -> torch.Tensor:
        """The total force, with what a subclass adds (moving obstacles); here nothing."""
        return force

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Write ``"action"`` from ``"observation"``; returns the same tensordict."""
        tensordict.set("action", self.actions(tensordict.get("observation")))
        return tensordict
