"""Residual actor: the potential-field controller plus a learned, bounded correction.

Residual policy learning (Silver et al. 2018; Johannink et al. 2019): ``a = clip(a_prior(s) +
scale * tanh(f(s)))`` where ``a_prior`` is the artificial potential field of
``usv_torchrl.planning.potential_field`` computed from the *same observation* and ``f`` an MLP
trained by DDPG through the critic ``Q(s, a)``. The last layer starts near zero, so training
starts from the controller (about three in four random maps solved) instead of from a random
policy, and DDPG only has to learn where the field goes wrong (pockets, gaps, the boat's
turning limits). Nothing but the observation is used: the actor plans on maps it never saw.

The clip uses a straight-through gradient: the prior often sits on the action bounds (full
rudder), where a plain clamp would pass no gradient to the correction at all.
"""

from __future__ import annotations

from typing import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from usv_torchrl.agents.networks import FINAL_LAYER_INIT, _last_linear, _mlp
from usv_torchrl.envs.kinematics import KinematicLimits
from usv_torchrl.planning.potential_field import PotentialFieldPolicy

__all__ = ["ResidualActor", "make_residual_actor"]


class ResidualActor(TensorDictModuleBase):
    """``"observation" -> "action"``: potential field + ``scale * tanh(MLP)``, clipped to [-1, 1]."""

    in_keys = ["observation"]
    out_keys = ["action"]

    def __init__(self, prior: PotentialFieldPolicy, net: nn.Module, scale: float) -> None:
        super().__init__()
        if not 0.0 < scale <= 2.0:
            raise ValueError(f"algo.residual.scale must lie in (0, 2], got {scale!r}")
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


def make_residual_actor(
    observation_dim: int,
    k: int,
    obs_scale: float,
    limits: KinematicLimits,
    hidden: Sequence[int] = (256, 256),
    activation: str = "relu",
    scale: float = 1.0,
    prior_gains: dict | None = None,
    device: torch.device | str = "cpu",
) -> ResidualActor:
    prior_gains = dict(prior_gains or {})
    unknown = sorted(set(prior_gains) - set(PotentialFieldPolicy.GAIN_NAMES))
    if unknown:
        raise ValueError(f"algo.residual.prior_gains: unknown gain(s) {unknown}; "
                         f"known: {list(PotentialFieldPolicy.GAIN_NAMES)}")
    prior = PotentialFieldPolicy(int(k), float(obs_scale), limits, **prior_gains)
    if prior.observation_dim != int(observation_dim):
        raise ValueError(f"residual actor: the observation has {observation_dim} features, "
                         f"the potential field expects {prior.observation_dim} (k={k})")
    net = _mlp(int(observation_dim), 2, hidden, activation)
    last = _last_linear(net)
    with torch.no_grad():
        last.weight.uniform_(-FINAL_LAYER_INIT, FINAL_LAYER_INIT)
        last.bias.uniform_(-FINAL_LAYER_INIT, FINAL_LAYER_INIT)
    return ResidualActor(prior, net, scale).to(device)
