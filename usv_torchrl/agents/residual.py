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
vessels' predicted tracks, by the Rules when giving way. ``prior="velocity_obstacle"`` takes the
``vo`` baseline instead (``usv_torchrl.controllers.velocity_obstacle``: sampled commands outside
the vessels' velocity obstacles, from the same observation).

The prior is a pure function of the observation, so a training run may compute it once per stored
transition (``PRIOR_KEY`` and ``("next", PRIOR_KEY)`` in the replay buffer, ``algo.residual.cache_prior``)
instead of twice in every update: the actor reads the key where the tensordict holds it.

The clip uses a straight-through gradient: the prior often sits on the action bounds (full
rudder), where a plain clamp would pass no gradient to the correction at all.
"""

from __future__ import annotations

import inspect
from typing import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from usv_torchrl.agents.networks import FINAL_LAYER_INIT, build_mlp
from usv_torchrl.controllers.moving_potential_field import MovingPotentialFieldPolicy
from usv_torchrl.controllers.potential_field import PotentialFieldPolicy
from usv_torchrl.controllers.velocity_obstacle import VelocityObstaclePolicy
from usv_torchrl.envs.kinematics import KinematicLimits
from usv_torchrl.errors import ConfigError

__all__ = ["PRIOR_KEY", "PRIORS", "ResidualActor", "build_residual_actor"]

#: where a transition may hold the prior's action for its observation (``cache_prior``)
PRIOR_KEY = "prior_action"
#: the controllers a residual actor may start from (``algo.residual.prior``)
PRIORS = ("potential_field", "velocity_obstacle")


class ResidualActor(TensorDictModuleBase):
    """``"observation" -> "action"``: potential field + ``scale * tanh(MLP)``, clipped to [-1, 1]."""

    in_keys = ["observation"]
    out_keys = ["action"]

    def __init__(self, prior: nn.Module, net: nn.Module, scale: float, read_cached_prior: bool = False) -> None:
        super().__init__()
        if not 0.0 < scale <= 2.0:
            raise ConfigError(f"algo.residual.scale must lie in (0, 2], got {scale!r}")
        self.prior, self.net, self.scale = prior, net, float(scale)
        if read_cached_prior:  # declared, so that TorchRL's losses keep the key when they select in_keys
            self.in_keys = ["observation", PRIOR_KEY]

    def prior_actions(self, obs: torch.Tensor) -> torch.Tensor:
        """The prior's action ``[*B, 2]`` for observations ``[*B, D]`` (no gradient)."""
        with torch.no_grad():
            return self.prior.actions(obs)

    def correction(self, obs: torch.Tensor) -> torch.Tensor:
        """``tanh(MLP(obs))`` in [-1, 1]: the correction before ``scale``."""
        return torch.tanh(self.net(obs))

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        obs = td.get("observation")
        prior = td.get(PRIOR_KEY, None)
        if prior is None:
            prior = self.prior_actions(obs)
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
    prior: str = "potential_field",
    read_cached_prior: bool = False,
) -> ResidualActor:
    """The potential field for ``k`` observed obstacles (``prior_gains``: its keyword arguments) plus
    ``scale * tanh(MLP)`` with ``hidden`` widths, for an observation of ``observation_dim`` features.
    With ``k_vessels`` vessel slots or the flow sensor (``observe_current``) the field is
    :class:`MovingPotentialFieldPolicy`, whose vessel gains ``prior_gains`` may also set.
    ``prior="velocity_obstacle"``: the :class:`VelocityObstaclePolicy` (``prior_gains``: its
    keyword arguments, ``algo.residual.vo_params``). ``read_cached_prior``: the actor declares and
    reads ``PRIOR_KEY``."""
    prior_gains = dict(prior_gains or {})
    if prior not in PRIORS:
        raise ConfigError(f"algo.residual.prior: unknown prior {prior!r} (known: {', '.join(PRIORS)})")
    moving = bool(k_vessels) or bool(observe_current)
    if prior == "velocity_obstacle":
        known = tuple(p for p in inspect.signature(VelocityObstaclePolicy).parameters
                      if p not in ("k", "k_vessels", "obs_scale", "limits", "observe_current"))
    else:
        known = PotentialFieldPolicy.GAIN_NAMES + (MovingPotentialFieldPolicy.VESSEL_GAIN_NAMES if moving else ())
    unknown = sorted(set(prior_gains) - set(known))
    if unknown:
        block = "vo_params" if prior == "velocity_obstacle" else "prior_gains"
        raise ConfigError(f"algo.residual.{block}: unknown key(s) {unknown} of the {prior} prior; "
                          f"known: {list(known)}"
                          + ("" if moving or prior != "potential_field" else " (vessel gains need env.k_vessels > 0)"))
    if prior == "velocity_obstacle":
        prior_policy = VelocityObstaclePolicy(int(k), int(k_vessels), float(obs_scale), limits,
                                              observe_current=bool(observe_current), **prior_gains)
    elif moving:
        prior_policy = MovingPotentialFieldPolicy(int(k), int(k_vessels), float(obs_scale), limits,
                                                  observe_current=bool(observe_current), **prior_gains)
    else:
        prior_policy = PotentialFieldPolicy(int(k), float(obs_scale), limits, **prior_gains)
    if prior_policy.observation_dim != int(observation_dim):
        what = "the potential field" if prior == "potential_field" else "the velocity-obstacle planner"
        raise ValueError(f"residual actor: the observation has {observation_dim} features, "
                         f"{what} expects {prior_policy.observation_dim} (k={k}, k_vessels={k_vessels}, "
                         f"observe_current={bool(observe_current)})")
    # Near-zero last layer: training starts from the potential field itself.
    net = build_mlp(int(observation_dim), 2, hidden, activation, final_init=FINAL_LAYER_INIT)
    return ResidualActor(prior_policy, net, scale, read_cached_prior=read_cached_prior).to(device)
