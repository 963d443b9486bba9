"""Exploration noise for the deterministic DDPG actor.

The paper (Hua et al. 2024, Eq. 12) adds Gaussian noise to the deterministic
action and lets its variance decay as ``phi = 1 / step``.
:class:`InverseStepGaussianNoise` implements this on top of TorchRL's
:class:`~torchrl.modules.AdditiveGaussianModule`, whose ``step()`` only knows a
linear schedule: we keep its noise/clipping/exploration-mode logic and replace
``step()`` by a closed-form schedule of the accumulated step count.

Every noise module here:

* acts only in ``ExplorationType.RANDOM`` mode (the collector default, and the
  default when no mode is set) -- under
  ``set_exploration_type(ExplorationType.DETERMINISTIC)`` the actor's action is
  passed through untouched (inherited from TorchRL's ``forward``);
* clips the noisy action to the action spec bounds;
* keeps its schedule state in registered buffers (``sigma`` / ``eps`` and
  ``step_count``), so ``state_dict()`` checkpoints restore it;
* is advanced by the training loop with ``noise.step(n)``, where ``n`` is the
  number of vectorized env steps just collected (a collector batch of
  ``frames_per_batch`` frames over ``N`` envs is ``frames_per_batch // N`` steps).
  The noise module is the last one of the policy: ``policy[-1].step(n)``, or
  :func:`get_noise_module`.
"""

from __future__ import annotations

import math

import torch
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torchrl.data import TensorSpec
from torchrl.modules import AdditiveGaussianModule, OrnsteinUhlenbeckProcessModule

from usv_torchrl.agents.networks import unbatched_action_spec
from usv_torchrl.errors import ConfigError

__all__ = [
    "NOISE_SCHEDULES",
    "ConstantGaussianNoise",
    "InverseStepGaussianNoise",
    "OUNoise",
    "ScheduledGaussianNoise",
    "get_noise_module",
    "build_exploration_policy",
]

NOISE_SCHEDULES = ("inverse_step", "constant", "ou")


class ScheduledGaussianNoise(AdditiveGaussianModule):
    """Additive N(0, sigma_t^2) noise where ``sigma_t`` is a closed-form function of the step count.

    Subclasses implement :meth:`sigma_at`. ``step(n)`` adds ``n`` to the
    ``step_count`` buffer and recomputes the ``sigma`` buffer; unlike
    ``AdditiveGaussianModule.step`` it does not loop ``n`` times, so stepping
    by a whole collector batch is O(1).
    """

    def __init__(
        self,
        spec: TensorSpec,
        sigma_max: float,
        sigma_min: float,
        *,
        action_key="action",
        device: torch.device | str | None = None,
    ) -> None:
        # The parent's sigma_init/sigma_end/annealing_num_steps only drive its
        # linear step(), which is overridden; they are kept for its checks and repr.
        super().__init__(
            spec=unbatched_action_spec(spec),
            sigma_init=float(sigma_max),
            sigma_end=float(sigma_min),
            annealing_num_steps=1,
            mean=0.0,
            std=1.0,
            action_key=action_key,
            device=device,
        )
        # int64: the step count of a long run exceeds float32's exact integers.
        self.register_buffer("step_count", torch.zeros((), dtype=torch.int64, device=device))
        # A factor on the schedule's sigma (``set_gain``; 1: the schedule itself).
        self.register_buffer("gain", torch.ones((), device=device))
        self._set_sigma()

    def sigma_at(self, t: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def _set_sigma(self) -> None:
        self.sigma.fill_(self.sigma_at(float(self.step_count.item())) * float(self.gain))

    @torch.no_grad()
    def set_gain(self, gain: float) -> None:
        """Scale the schedule's sigma by ``gain`` from now on (the step count is unchanged)."""
        if not gain >= 0:
            raise ValueError(f"set_gain() needs a gain >= 0, got {gain}")
        self.gain.fill_(float(gain))
        self._set_sigma()

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        # Checkpoints written before the gain existed ran the schedule itself.
        state_dict.setdefault(prefix + "gain", torch.ones((), device=self.gain.device))
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)

    @torch.no_grad()
    def step(self, frames: int = 1) -> None:
        """Advance the schedule by ``frames`` vectorized env steps."""
        frames = int(frames)
        if frames < 0:
            raise ValueError(f"step() needs a non-negative number of steps, got {frames}")
        self.step_count.add_(frames)
        self._set_sigma()


class InverseStepGaussianNoise(ScheduledGaussianNoise):
    r"""The paper's Eq. 12: Gaussian action noise whose variance decays as 1/step.

    .. math::
        a_t = \mathrm{clip}(\mu(s_t) + \sigma_t \epsilon),\quad \epsilon \sim N(0, I),\quad
        \sigma_t^2 = \max\left(\mathrm{scale}^2 \frac{d}{d + t},\ \mathrm{floor}^2\right)

    with ``t`` the number of env steps accumulated by :meth:`step` and ``d``
    = ``decay_steps``. With ``decay_steps=1`` and ``scale=1`` this is exactly
    ``sigma_t^2 = 1 / (1 + t)``, i.e. the paper's ``phi = 1 / step`` counted
    from step 1 (no division by zero at ``t = 0``); a larger ``decay_steps``
    stretches the schedule (the variance halves after ``d`` steps) and
    ``floor`` keeps a minimum standard deviation for late exploration.

    Args:
        spec: the action spec (bounds used for clipping); batched or not.
        scale: initial standard deviation ``sigma_0``.
        floor: minimum standard deviation.
        decay_steps: ``d`` above, > 0.
    """

    def __init__(
        self,
        spec: TensorSpec,
        scale: float = 1.0,
        floor: float = 0.0,
        decay_steps: float = 1.0,
        *,
        action_key="action",
        device: torch.device | str | None = None,
    ) -> None:
        _check_noise_args(scale, floor, decay_steps)
        self.scale = float(scale)
        self.floor = float(floor)
        self.decay_steps = float(decay_steps)
        super().__init__(
            spec,
            sigma_max=max(self.scale, self.floor),
            sigma_min=self.floor,
            action_key=action_key,
            device=device,
        )

    def sigma_at(self, t: float) -> float:
        variance = self.scale**2 * self.decay_steps / (self.decay_steps + t)
        return math.sqrt(max(variance, self.floor**2))

    def extra_repr(self) -> str:
        return f"scale={self.scale}, floor={self.floor}, decay_steps={self.decay_steps}"


class ConstantGaussianNoise(ScheduledGaussianNoise):
    """Additive Gaussian noise with a fixed standard deviation ``scale`` (schedule ``constant``)."""

    def __init__(
        self,
        spec: TensorSpec,
        scale: float = 0.1,
        *,
        action_key="action",
        device: torch.device | str | None = None,
    ) -> None:
        _check_noise_args(scale, 0.0, 1.0)
        self.scale = float(scale)
        super().__init__(spec, sigma_max=self.scale, sigma_min=self.scale, action_key=action_key,
                         device=device)

    def sigma_at(self, t: float) -> float:
        return self.scale

    def extra_repr(self) -> str:
        return f"scale={self.scale}"


class OUNoise(OrnsteinUhlenbeckProcessModule):
    """TorchRL's Ornstein-Uhlenbeck noise with its eps annealing disabled (schedule ``ou``).

    The OU increment is ``theta * (mu - x) * dt + sigma * sqrt(dt) * W`` (TorchRL's
    default ``dt = 0.01``), scaled by the constant ``eps = scale`` and added to
    the action, which is then clipped to the spec. ``step(n)`` only counts steps
    (TorchRL's ``step`` loops ``n`` times to anneal eps linearly; with annealing
    disabled that loop is pure overhead).

    The process state lives in the tensordict (``_ou_prev_noise``,
    ``_ou_steps``) and is reset where ``"is_init"`` is True: give the env an
    ``InitTracker`` transform, otherwise TorchRL warns at every call and the
    noise is never reset between episodes.
    """

    def __init__(
        self,
        spec: TensorSpec,
        scale: float = 1.0,
        theta: float = 0.15,
        sigma: float = 0.2,
        *,
        action_key="action",
        device: torch.device | str | None = None,
    ) -> None:
        _check_noise_args(scale, 0.0, 1.0)
        if theta < 0 or sigma < 0:
            raise ConfigError(f"algo.noise: ou_theta and ou_sigma must be >= 0, got {theta}, {sigma}")
        super().__init__(
            spec=unbatched_action_spec(spec),
            eps_init=float(scale),
            eps_end=float(scale),
            annealing_num_steps=1,
            theta=float(theta),
            sigma=float(sigma),
            action_key=action_key,
            device=device,
        )
        self.register_buffer("step_count", torch.zeros((), dtype=torch.int64, device=device))

    @torch.no_grad()
    def step(self, frames: int = 1) -> None:
        frames = int(frames)
        if frames < 0:
            raise ValueError(f"step() needs a non-negative number of steps, got {frames}")
        self.step_count.add_(frames)


def _check_noise_args(scale: float, floor: float, decay_steps: float) -> None:
    if not scale >= 0:
        raise ConfigError(f"algo.noise.scale must be >= 0, got {scale}")
    if not floor >= 0:
        raise ConfigError(f"algo.noise.floor must be >= 0, got {floor}")
    if not decay_steps > 0:
        raise ConfigError(f"algo.noise.decay_steps must be > 0, got {decay_steps}")


def build_exploration_policy(
    actor: TensorDictModuleBase,
    action_spec: TensorSpec,
    schedule: str,
    scale: float,
    floor: float,
    decay_steps: float,
    ou_theta: float = 0.15,
    ou_sigma: float = 0.2,
) -> TensorDictSequential:
    """Wrap the deterministic actor with exploration noise: ``TensorDictSequential(actor, noise)``.

    Args:
        actor: the deterministic actor (shared by reference, not copied: training
            the actor updates the exploration policy too).
        action_spec: bounds for clipping the noisy action; batched or not.
        schedule (``algo.noise.schedule``):
            ``inverse_step``: :class:`InverseStepGaussianNoise` (paper Eq. 12,
            variance ``max(scale^2 d / (d + t), floor^2)``);
            ``constant``: :class:`ConstantGaussianNoise` with std ``scale``
            (``floor`` and ``decay_steps`` unused);
            ``ou``: :class:`OUNoise` with eps ``scale``, ``theta=ou_theta``,
            ``sigma=ou_sigma`` (``floor`` and ``decay_steps`` unused).
        scale, floor, decay_steps: see above.

    The noise module is ``policy[-1]``; call ``policy[-1].step(n)`` after each
    collected batch of ``n`` vectorized env steps.
    """
    device = _module_device(actor)
    if schedule == "inverse_step":
        noise = InverseStepGaussianNoise(action_spec, scale, floor, decay_steps, device=device)
    elif schedule == "constant":
        noise = ConstantGaussianNoise(action_spec, scale, device=device)
    elif schedule == "ou":
        noise = OUNoise(action_spec, scale, theta=ou_theta, sigma=ou_sigma, device=device)
    else:
        raise ConfigError(
            f"algo.noise.schedule: unknown noise schedule {schedule!r}; "
            f"expected one of {list(NOISE_SCHEDULES)}"
        )
    return TensorDictSequential(actor, noise)


def get_noise_module(policy: TensorDictSequential) -> TensorDictModuleBase:
    """Return the noise module of a policy built by :func:`build_exploration_policy`."""
    return policy.module[-1]


def _module_device(module: torch.nn.Module) -> torch.device | None:
    for p in module.parameters():
        return p.device
    return None
