"""Residual actor: the potential-field controller plus a learned, bounded correction.

Residual policy learning (Silver et al. 2018; Johannink et al. 2019): ``a = clip(a_prior(s) +
scale * tanh(f(s)))`` where ``a_prior`` is the artificial potential field of
``usv_torchrl.controllers.potential_field`` computed from the *same observation* and ``f`` an MLP
trained by DDPG through the critic ``Q(s, a)``. The last layer starts near zero, so training
starts from the controller (about three in four random maps solved) instead of from a random
policy, and DDPG only has to learn where the field goes wrong (pockets, gaps, the boat's
turning limits). Nothing but the observation is used: the actor plans on maps it never saw.
Where the observation holds vessel slots (or the flow sensor), the prior is the potential field with
moving obstacles (``usv_torchrl.controllers.moving_potential_field``, the ``apf_moving`` baseline),
which reads them: the correction then starts from a controller that already steers off the
vessels' predicted tracks, by the Rules when giving way.

The clip uses a straight-through gradient: the prior often sits on the action bounds (full
rudder), where a plain clamp would pass no gradient to the correction at all.
"""

from __future__ import annotations

from typing import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from usv_torchrl.agents.networks import FINAL_LAYER_INIT, build_mlp
from usv_torchrl.controllers.moving_potential_field import MovingPotentialFieldPolicy
from usv_torchrl.controllers.potential_field import PotentialFieldPolicy
from usv_torchrl.envs.kinematics import KinematicLimits
from usv_torchrl.errors import ConfigError

__all__ = ["ResidualActor", "build_residual_actor"]


class ResidualActor(TensorDictModuleBase):
    """``"observation" -> "action"``: potential field + ``scale * tanh(MLP)``, clipped to [-1, 1]."""

    in_keys = ["observation"]
    out_keys = ["action"]

    def __init__(self, prior: PotentialFieldPolicy, net: nn.Module, scale: float) -> None:
        super().__init__()
        if not 0.0 < scale <= 2.0:
            raise ConfigError(f"algo.residual.scale must lie in (0, 2], got {scale!r}")
        self.prior, self.net, self.scale = prior, net, float(scale)

    def correction(self, obs: torch.Tensor) -> torch.Tensor:
        """``tanh(MLP(obs))`` in [-1, 1]: the correction before ``scale``."""
        return torch.tanh(self.net(obs))

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        obs = td.get("observation")
        with torch.no_grad():
            prior = self.prior.actions(obs)
        raw = prior + self.scale * self.correction(obs)
        td.set("action", raw + (raw.clamp(-1.0, 1.0) - raw).detach())  # straight-through clip
        return td


def build_residual_actor(
    observation_dim: int,
    k: int,
    obs_scale: float,
    limits: KinematicLimits,
    hidden: Sequence[int] = (256, 256),
    activation: str = "relu",
    scale: float = 1.0,
    prior_gains: dict | None = None,
    device: torch.device | str = "cpu",
    k_vessels: int = 0,
    observe_current: bool = False,
) -> ResidualActor:
    """The potential field for ``k`` observed obstacles (``prior_gains``: its keyword arguments) plus
    ``scale * tanh(MLP)`` with ``hidden`` widths, for an observation of ``observation_dim`` features.
    With ``k_vessels`` vessel slots or the flow sensor (``observe_current``) the field is
    :class:`MovingPotentialFieldPolicy`, whose vessel gains ``prior_gains`` may also set."""
    prior_gains = dict(prior_gains or {})
    moving = bool(k_vessels) or bool(observe_current)
    known = PotentialFieldPolicy.GAIN_NAMES + (MovingPotentialFieldPolicy.VESSEL_GAIN_NAMES if moving else ())
    unknown = sorted(set(prior_gains) - set(known))
    if unknown:
        raise ConfigError(f"algo.residual.prior_gains: unknown gain(s) {unknown}; known: {list(known)}"
                          + ("" if moving else " (vessel gains need env.k_vessels > 0)"))
    if moving:
        prior = MovingPotentialFieldPolicy(int(k), int(k_vessels), float(obs_scale), limits,
                                           observe_current=bool(observe_current), **prior_gains)
    else:
        prior = PotentialFieldPolicy(int(k), float(obs_scale), limits, **prior_gains)
    if prior.observation_dim != int(observation_dim):
        raise ValueError(f"residual actor: the observation has {observation_dim} features, "
                         f"the potential field expects {prior.observation_dim} (k={k}, k_vessels={k_vessels}, "
                         f"observe_current={bool(observe_current)})")
    # Near-zero last layer: training starts from the potential field itself.
    net = build_mlp(int(observation_dim), 2, hidden, activation, final_init=FINAL_LAYER_INIT)
    return ResidualActor(prior, net, scale).to(device)
