"""Second-order USV kinematics (Hua et al. 2024, Eq. 3), batched over boats.

State: position (x, y), heading psi, forward speed v, angular velocity omega. The action sets the
two accelerations, the model integrates them with every limit of the paper applied:

- ``action[:, 0]`` (steering) in [-1, 1] -> angular acceleration ``a_omega = action * max_angular_acceleration``.
  It stands in for the paper's rudder angle: on a displacement hull the rudder angle sets the
  yaw moment, i.e. the angular acceleration, not the heading itself.
- ``action[:, 1]`` (propulsion) in [-1, 1] -> forward acceleration ``a_v = action * max_acceleration``
  (negative brakes). It stands in for the paper's speed command through the throttle.

Integration over one step ``dt`` (semi-implicit: velocities first, then the pose):

    v'      = clip(v + a_v dt, min_speed, max_speed)
    omega'  = clip(omega + a_omega dt, -max_angular_velocity, max_angular_velocity)
    dpsi    = clip(omega' dt, -max_heading_change, max_heading_change) * min(1, v' / steerage_speed)
    psi'    = wrap(psi + dpsi)
    (x, y)' = (x, y) + chord * (cos, sin)(psi + dpsi / 2),  chord = v' dt sinc(dpsi / 2)

The position update is the exact arc of a constant turn rate over the step (its chord), so a
boat at full speed advances 1 m straight and 0.995 m while turning at 20 deg/step. The bounded
angular velocity and heading change bound the turn per step, and the steerage factor
``min(1, v' / steerage_speed)`` keeps the boat from turning on the spot: like a real hull, it
needs way on (water flowing past the rudder) to turn. Above ``steerage_speed`` (0.1 m/s by
default) the paper's limits apply unchanged; set it to 0 for the bare Eq. 3.

A current (``usv_torchrl.envs.currents``) carries the boat: its velocity ``c`` at the boat's
position at the start of the step is added to the displacement through the water,
``(x, y)' += c dt`` (explicit Euler in the field). Speed, heading and turn stay those through
the water (the rudder and the engine work against the water, not the ground).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from usv_torchrl.errors import ConfigError


@dataclass(frozen=True)
class KinematicLimits:
    """The paper's limits (Section 3.1), validated.

    Every one is an option of the environment: the values and their defaults are written once, in
    ``USVEnvConfig``, and ``USVEnvConfig(...).kinematics`` builds this object from them (the
    paper's limits: ``USVEnvConfig().kinematics``).
    """

    dt: float
    min_speed: float
    max_speed: float
    max_acceleration: float
    max_angular_acceleration_deg: float
    max_angular_velocity_deg: float
    max_heading_change_deg: float
    steerage_speed: float

    def __post_init__(self) -> None:
        for name in ("dt", "max_speed", "max_acceleration", "max_angular_acceleration_deg",
                     "max_angular_velocity_deg", "max_heading_change_deg"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"kinematics.{name} must be a positive finite number, got {value!r}")
        if not (isinstance(self.steerage_speed, (int, float)) and 0.0 <= self.steerage_speed <= self.max_speed):
            raise ConfigError(f"kinematics.steerage_speed must lie in [0, max_speed], got {self.steerage_speed!r}")
        if not (0.0 <= self.min_speed < self.max_speed):
            raise ConfigError(
                f"kinematics.min_speed must lie in [0, max_speed), got {self.min_speed!r} "
                f"(max_speed={self.max_speed!r})"
            )

    @property
    def max_angular_acceleration(self) -> float:
        return math.radians(self.max_angular_acceleration_deg)

    @property
    def max_angular_velocity(self) -> float:
        return math.radians(self.max_angular_velocity_deg)

    @property
    def max_heading_change(self) -> float:
        return math.radians(self.max_heading_change_deg)


def wrap_angle(angle: torch.Tensor) -> torch.Tensor:
    """Wrap to [-pi, pi)."""
    return torch.remainder(angle + math.pi, 2 * math.pi) - math.pi


def integrate(
    limits: KinematicLimits,
    action: torch.Tensor,
    position: torch.Tensor,
    heading: torch.Tensor,
    speed: torch.Tensor,
    angular_velocity: torch.Tensor,
    current: torch.Tensor | None = None,
):
    """One step for every boat. Shapes: action [N, 2], position [N, 2], current [N, 2] (m/s, or
    None for still water), the rest [N].

    Returns ``(position, heading, speed, angular_velocity, heading_change, forward_distance)``;
    ``forward_distance`` is the distance through the water (with a current, the distance over
    ground is ``|position' - position|``).
    """
    action = action.clamp(-1.0, 1.0)
    dt = limits.dt
    speed = (speed + action[:, 1] * (limits.max_acceleration * dt)).clamp(limits.min_speed, limits.max_speed)
    w = limits.max_angular_velocity
    angular_velocity = (angular_velocity + action[:, 0] * (limits.max_angular_acceleration * dt)).clamp(-w, w)
    heading_change = (angular_velocity * dt).clamp(-limits.max_heading_change, limits.max_heading_change)
    if limits.steerage_speed > 0:
        heading_change = heading_change * (speed / limits.steerage_speed).clamp(max=1.0)
    half = 0.5 * heading_change
    forward_distance = speed * dt * torch.sinc(half / math.pi)  # torch.sinc(x) = sin(pi x) / (pi x)
    mid = heading + half
    x = position[:, 0] + forward_distance * mid.cos()
    y = position[:, 1] + forward_distance * mid.sin()
    if current is not None:
        x, y = x + current[:, 0] * dt, y + current[:, 1] * dt
    position = torch.stack((x, y), dim=-1)
    heading = wrap_angle(heading + heading_change)
    return position, heading, speed, angular_velocity, heading_change, forward_distance
