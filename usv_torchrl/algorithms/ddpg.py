"""The DDPG family: ``improved_ddpg`` (the paper's method), its paper variant, plain ``ddpg`` and the
``generalist``, learned by DDPG or, with ``algo.family=td3``, by TD3 (``td3.py``).

What separates the presets is configuration only (reward, region restriction, replay alpha, number
of collectors, noise schedule, residual actor); the DDPG learner is TorchRL's ``DDPGLoss`` with
target actor and critic, TD(0), ``SoftUpdate(tau)``, a ``TensorDictPrioritizedReplayBuffer`` whose
priority is |TD error| and whose importance weights weight the loss.

This module also holds what the two learners share: the family's schema :class:`DDPGAlgoConfig`
(``ddpg_config``, which every DDPG-family preset extends) and the off-policy actor-critic base
:class:`OffPolicyActorCritic` (networks, exploration noise, buffer, checkpoints).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from typing import Any, ClassVar

import torch
from tensordict.nn import TensorDictSequential
from torchrl.data import Bounded

from usv_torchrl.agents import build_ddpg_agent
from usv_torchrl.agents.residual import PRIOR_KEY, ResidualActor, build_residual_actor
from usv_torchrl.algorithms.base import ActionNoiseMixin, ActorCriticAlgoConfig, Algorithm, NoiseConfig
from usv_torchrl.algorithms.imitation import EXPERT_KEY, Demonstrator, Imitation, ImitationConfig
from usv_torchrl.algorithms.loss import (
    bound_copy,
    build_loss_forward,
    build_loss_module,
    build_optimizers,
    build_target_updater,
    set_adam_impl,
    update_step,
)
from usv_torchrl.algorithms.replay import STEPS_KEY, build_replay_buffer, n_step_transitions
from usv_torchrl.controllers.observation import observation_size
from usv_torchrl.envs.usv_env import OBSTACLE_FIELDS, USVEnvConfig
from usv_torchrl.errors import ConfigError

__all__ = [
    "DDPGAlgoConfig", "DDPGAlgorithm", "OffPolicyActorCritic", "ResidualConfig", "TD3Config",
    "configured_residual_actor",
]


#: ``algo.eval_actor``: which actor the greedy evaluations sail (``OffPolicyActorCritic.evaluated_actor``).
EVAL_ACTORS = ("online", "target")


# ------------------------------------------------------------------------------------------ schema
@dataclass
class TD3Config:
    """``algo.family: td3``: TorchRL's TD3Loss (twin critics, target smoothing, delayed actor).

    Read by ``td3.py``, defined here: every DDPG-family preset carries this block, because
    ``algo.family=td3`` switches the learner within the family schema, and ``td3.py`` builds on this
    module (so it cannot be imported from there).
    """

    policy_noise: float = 0.2  # std of the noise on the target action
    noise_clip: float = 0.5
    policy_delay: int = 2  # critic steps per actor step (and target update)


@dataclass
class ResidualConfig:
    """The actor as the potential-field controller plus a learned correction (``agents/residual.py``)."""

    enabled: bool = False
    scale: float = 1.0  # the correction is scale * tanh(MLP): 1.0 can undo any prior action
    # > 0: actor loss -Q / mean|Q| + penalty * mean(tanh(MLP)^2): stay near the controller
    # unless the critic says otherwise (the TD3+BC form, with the controller as the reference).
    penalty: float = 0.0
    # the controller the correction starts from: potential_field (with vessel slots or the flow sensor
    # the moving one, the apf_moving baseline) | velocity_obstacle (the vo baseline)
    prior: str = "potential_field"
    # the potential field's gains (``PotentialFieldPolicy`` keyword arguments); empty: its defaults
    prior_gains: dict[str, float] = field(default_factory=dict)
    # the velocity-obstacle planner's parameters (``VelocityObstaclePolicy`` keyword arguments), for
    # prior: velocity_obstacle (each prior its own block, as algo.td3 is TD3's: a preset's potential-field
    # gains stay where a derived preset switches the prior)
    vo_params: dict[str, Any] = field(default_factory=dict)
    # the prior's actions computed once per stored transition (observation and next observation)
    # instead of twice in every update; the same actions, batched differently (not bitwise)
    cache_prior: bool = False


@dataclass
class DDPGAlgoConfig(ActorCriticAlgoConfig):
    """The ``algo`` node of the DDPG family (learners ``ddpg`` and ``td3``), stored as ``ddpg_config``.
    Its defaults are the paper's method, ``improved_ddpg``."""

    actor_start_updates: int = 0  # critic-only updates first (the actor waits for a useful critic)
    # n-step TD targets (1: the paper's TD(0)): the goal and a hit reach the critic's targets of
    # the n - 1 steps before them in one update instead of n - 1 (``replay.n_step_transitions``).
    n_steps: int = 3
    critic_layer_norm: bool = True  # LayerNorm in the critic's hidden layers (bounds Q's features)
    # The 1/step decay (paper Eq. 12) within the run's length: with decay_steps 2000 sigma was still
    # 0.37 after 1000 episodes; 100 brings it to 0.20 by the end of the 16,000-frame budget, which the
    # last-100 training success of both boats needs (200 left the backward boat at 0.84; RESULTS.md
    # "A learner that drives").
    # Less noise (x 0.5) for a direction while its greedy boat arrives alone: the training boats of a
    # solved direction stop failing by noise alone (RESULTS.md "A learner that drives").
    noise: NoiseConfig = field(default_factory=lambda: NoiseConfig(decay_steps=100.0, arrived_scale=0.5))
    # One update per two frames: as good a learner per frame with demonstrations in the buffer, at
    # half the cost (the run is update-bound: issue 12's ten seeds in five minutes).
    updates_per_frame: float = 0.5

    # The buffer starts with 4000 transitions of the planner + tracker (about 130 episodes, not
    # counted in ``frames``) instead of 2000 random frames: with random warm-up the learner often
    # never found the goal on dense maps (RESULTS.md "A learner that drives"). The planner also
    # labels the states the boats visit, and the actor loss adds a cloning term whose weight falls
    # from 1 to 0.01 over the first 4000 of the run's 8064 updates: the backward boat no longer lags
    # the forward one after an early solved point (the worst-window row held on 50 of 50 seeds
    # against 40 of 50 with the demonstrations alone), and for the second half of the run the critic
    # drives the actor, so the final policy is DDPG's (kept at full weight, or at a floor of 0.1, the
    # actor becomes the planner's copy: the same paths with rl_weight=0). The floor of 0.01 keeps it
    # from losing its way after the handover (with 0: a greedy hit on 1 seed in 50; RESULTS.md "A
    # learner that drives").
    warmup_frames: int = 0
    imitation: ImitationConfig = field(
        default_factory=lambda: ImitationConfig(enabled=True, demo_frames=4000, bc_decay_updates=4000,
                                                bc_final_weight=0.01))

    ADDED_LATER: ClassVar[dict[str, Any]] = {"n_steps": 1, "critic_layer_norm": False, "eval_actor": "online",
                                             "noise": {"arrived_scale": 1.0},
                                             "imitation": {"bc_decay_updates": None, "bc_final_weight": 0.0}}
    td3: TD3Config = field(default_factory=TD3Config)
    residual: ResidualConfig = field(default_factory=ResidualConfig)
    # Cost of one gradient update (issue 12, BENCHMARKS.md); the defaults give bitwise TorchRL's own results.
    optimizer_impl: str = "foreach"  # foreach (bitwise = for_loop) | for_loop | fused (faster, other rounding)
    compile: bool = False  # torch.compile the loss forward (the 2nd update compiles; inductor caches it on disk)
    # The actor the greedy evaluations sail, the best checkpoint keeps and export writes: online (the
    # one the collectors explore with) | target (its Polyak average, the target actor of the critic's
    # targets, which moves tau per update and so swings less between evaluations: over 20 seeds the
    # worst training window after the solved point held in both directions on 19 against 17, and no
    # seed solved later than episode 352 against 452; RESULTS.md "A learner that drives")
    eval_actor: str = "target"
    # The actor the collectors' noisy boats sail, plus the noise: online (the default) | target (the
    # Polyak average; tried for the training windows after the solved point, worse on 4 seeds:
    # RESULTS.md "A learner that drives")
    explore_actor: str = "online"


def configured_residual_actor(config: DDPGAlgoConfig, observation_dim: int, env_options: dict,
                              device, read_cached_prior: bool = False) -> ResidualActor:
    """The residual actor of ``config`` (``algo.residual``, actor widths) for the observation layout
    of the env options ``env_options`` (the number of observed obstacles follows from its size, less
    the vessel slots and the flow sensor); ``read_cached_prior``: it reads ``PRIOR_KEY`` where given."""
    env_cfg = USVEnvConfig(**{k: v for k, v in env_options.items() if k in USVEnvConfig.__dataclass_fields__})
    k_vessels, observe_current = int(env_cfg.k_vessels), bool(env_cfg.observe_current)
    k = (observation_dim - observation_size(0, k_vessels, observe_current)) // len(OBSTACLE_FIELDS)
    residual = config.residual
    return build_residual_actor(observation_dim, k, env_cfg.obs_scale, env_cfg.kinematics,
                                hidden=tuple(config.actor_hidden), activation=config.activation,
                                scale=float(residual.scale),
                                prior_gains=dict(residual.vo_params if residual.prior == "velocity_obstacle"
                                                 else residual.prior_gains),
                                device=device, k_vessels=k_vessels, observe_current=observe_current,
                                prior=str(residual.prior), read_cached_prior=read_cached_prior)


# ------------------------------------------------------------------------------------ shared base
class OffPolicyActorCritic(ActionNoiseMixin, Algorithm):
    """A deterministic actor (or the residual actor) and a critic Q(s, a) sized for the envs, the
    actor plus exploration noise as the collectors' policy, and one prioritized buffer.

    Subclasses build the loss (with its target networks), the optimizers and ``update``; the
    checkpoint layout (actor, loss, optimizers, noise, update count, optional buffer) is shared.
    """

    config_class = DDPGAlgoConfig
    config: DDPGAlgoConfig

    def __init__(self, config: DDPGAlgoConfig, envs, device="cpu") -> None:
        super().__init__(config, envs, device)
        env = self.envs[0]
        # Built before the residual actor even when it replaces the actor: the critic is this one,
        # and the draw order of the initial weights stays that of every earlier run.
        self.actor, self.critic = build_ddpg_agent(
            env.observation_dim, env.action_spec, actor_hidden=tuple(config.actor_hidden),
            critic_hidden=tuple(config.critic_hidden), activation=config.activation, device=device,
            critic_layer_norm=bool(config.critic_layer_norm),
        )
        self.cache_prior = bool(config.residual.enabled and config.residual.cache_prior)
        if config.residual.enabled:
            self.actor = configured_residual_actor(config, env.observation_dim, env.options(), device,
                                                   read_cached_prior=self.cache_prior)
        self.n_steps = int(config.n_steps)
        if self.n_steps < 1:
            raise ConfigError(f"algo.n_steps must be an int >= 1, got {config.n_steps!r}")
        if self.n_steps > 1:
            self.buffer_keys = (*self.buffer_keys, STEPS_KEY)
        if self.cache_prior:
            self.buffer_keys = (*self.buffer_keys, PRIOR_KEY, ("next", PRIOR_KEY))
        self.add_noise(self.actor, env.action_spec, config.noise, directions=len(self.envs))
        p = config.per
        self.buffer = build_replay_buffer(size=int(config.buffer_size), batch_size=int(config.batch_size),
                                          alpha=float(p.alpha), beta=float(p.beta), eps=float(p.eps),
                                          device=device)
        self.updates = 0  # gradient updates so far
        self.last_penalty: float | None = None  # the update's mean |correction|^2 (residual actor), once computed
        if config.eval_actor not in EVAL_ACTORS:
            raise ConfigError(f"algo.eval_actor: expected one of {list(EVAL_ACTORS)}, got {config.eval_actor!r}")
        self._target_actor = None  # the evaluated actor of eval_actor=target, built at its first use
        if config.explore_actor not in EVAL_ACTORS:
            raise ConfigError(f"algo.explore_actor: expected one of {list(EVAL_ACTORS)}, got "
                              f"{config.explore_actor!r}")

    def collector_policy(self, i: int):
        return self.direction_policy(i)

    def direction_policy(self, i: int):
        """Collector ``i``'s noisy policy; with ``algo.explore_actor=target`` the target actor's copy
        (it holds the loss module's target parameters, so it follows the soft updates) sails it."""
        if self.config.explore_actor == "online":
            return super().direction_policy(i)
        return TensorDictSequential(self._target_actor_copy(), self.direction_noise(i))

    def _target_actor_copy(self):
        if self._target_actor is None:
            self._target_actor = bound_copy(self.actor, self.loss.target_actor_network_params)
        return self._target_actor

    @property
    def evaluated_actor(self):
        """``actor``, or with ``algo.eval_actor=target`` a copy of it that holds the loss module's
        target actor parameters themselves (not copies of them: soft updates and checkpoint loads
        write those tensors in place, so the copy follows them)."""
        if self.config.eval_actor == "online":
            return self.actor
        return self._target_actor_copy()

    def pretrain(self) -> dict[str, float]:
        """``algo.imitation.demo_frames`` demonstrator transitions into the buffer (none: nothing)."""
        frames = int(self.config.imitation.demo_frames)
        if frames < 0:
            raise ConfigError(f"algo.imitation.demo_frames must be >= 0, got {frames}")
        if frames == 0:
            return {}
        demos = self.demonstrator().demonstrations(self.envs, frames, self.buffer_keys)
        self.store(demos)
        return {"demo_frames": float(sum(d.numel() for d in demos))}

    def demonstrator(self) -> Demonstrator:
        """The planner + tracker of the training maps (``algo.imitation``'s margin and lookahead)."""
        return Demonstrator(self.config.imitation, self.envs)

    def store(self, batches) -> None:
        """The collectors' ``[N, T]`` batches into the buffer, as n-step transitions if ``algo.n_steps > 1``."""
        for batch in batches:
            batch = n_step_transitions(batch.select(*self.buffer_keys, strict=False), float(self.config.gamma),
                                       self.n_steps)
            if self.cache_prior:  # after the n-step window: the prior of the state it bootstraps from
                batch.set(PRIOR_KEY, self.actor.prior_actions(batch.get("observation")))
                batch.set(("next", PRIOR_KEY), self.actor.prior_actions(batch.get(("next", "observation"))))
            self.buffer.extend(batch.select(*self.buffer_keys).reshape(-1))

    @property
    def residual_penalty(self) -> float:
        """``algo.residual.penalty`` where the residual actor is on (0 otherwise)."""
        residual = self.config.residual
        return float(residual.penalty) if residual.enabled else 0.0

    def residual_actor_loss(self, loss_actor, pred_value, observation):
        """``loss_actor / mean|Q| + penalty * mean |correction|^2`` (``algo.residual.penalty``): the
        TD3+BC form, with the residual actor's prior as the reference. Keeps ``last_penalty``."""
        q_scale = pred_value.detach().abs().mean().clamp_min(1e-3)
        penalty = self.actor.correction(observation).pow(2).sum(-1).mean()
        self.last_penalty = float(penalty.detach())
        return loss_actor / q_scale + self.residual_penalty * penalty

    def residual_metrics(self, batch) -> dict[str, float]:
        """``residual_correction`` (train/residual_correction): how far the learned part moves the
        prior on the sample, mean |tanh(MLP)|^2; from the actor loss where it computed it."""
        if not self.config.residual.enabled:
            return {}
        if self.last_penalty is None:
            with torch.no_grad():
                self.last_penalty = float(self.actor.correction(batch.get("observation")).pow(2).sum(-1).mean())
        return {"residual_correction": self.last_penalty}

    def state_dict(self, with_buffer: bool = False) -> dict[str, Any]:
        return {
            "actor": self.actor.state_dict(),
            "loss": self.loss.state_dict(),
            "actor_opt": self.actor_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            **self.noise_state_dict(),
            # what evaluate and export load: the actor the run evaluated, where it is not ``actor``
            **({} if self.config.eval_actor == "online" else {"evaluated_actor": self.evaluated_actor.state_dict()}),
            "updates": self.updates,
            "buffer": self.buffer.state_dict() if with_buffer else None,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        # The loss holds the online actor and critic by reference: its state restores them too.
        self.loss.load_state_dict(state["loss"])
        self.actor_opt.load_state_dict(state["actor_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        for opt in (self.actor_opt, self.critic_opt):  # the run's algo.optimizer_impl, not the checkpoint's
            set_adam_impl(opt, self.config.optimizer_impl)
        self.load_noise_state_dict(state)
        self.updates = int(state.get("updates", 0))
        if state.get("buffer") is not None:
            self.buffer.load_state_dict(state["buffer"])

    @classmethod
    def eval_actor_from_state(cls, state, device="cpu"):
        config = cls.config_class.from_dict(state["config"]["algo"])
        observation_dim = int(state["observation_dim"])
        if config.residual.enabled:
            actor = configured_residual_actor(config, observation_dim, state["env_options"], device)
        else:
            actor, _ = build_ddpg_agent(
                observation_dim, Bounded(-1.0, 1.0, shape=(2,)), actor_hidden=tuple(config.actor_hidden),
                critic_hidden=tuple(config.critic_hidden), activation=config.activation, device=device,
            )
        if "algorithm" in state:
            algorithm = state["algorithm"]
            actor.load_state_dict(algorithm.get("evaluated_actor", algorithm["actor"]))
        else:  # an exported actor file: its actor is the evaluated one
            actor.load_state_dict(state["actor"])
        return actor


# ------------------------------------------------------------------------------------------ DDPG
class DDPGAlgorithm(OffPolicyActorCritic):
    """DDPG (``algo.family: ddpg``), with the imitation option (``algo.imitation``) and the residual
    actor's penalty (``algo.residual.penalty``) in the actor loss."""

    def __init__(self, config: DDPGAlgoConfig, envs, device="cpu") -> None:
        super().__init__(config, envs, device)
        self.loss = build_loss_module(self.actor, self.critic, gamma=float(config.gamma))
        self.target_updater = build_target_updater(self.loss, tau=float(config.tau))
        self.actor_opt, self.critic_opt = build_optimizers(self.loss, config.actor_lr, config.critic_lr,
                                                           weight_decay=config.weight_decay,
                                                           impl=config.optimizer_impl)
        self.loss_forward = build_loss_forward(self.loss, config.compile)
        self.imitation = None
        if config.imitation.enabled:
            if int(config.warmup_frames) > 0:
                # Random warm-up actions bypass the policy, so those frames would carry no label.
                raise ConfigError("algo.imitation.enabled needs algo.warmup_frames=0 (the demonstrations "
                                  "replace the warm-up); a random warm-up needs algo.imitation.enabled=false")
            self.imitation = Imitation(config.imitation, self.envs, self.actor, self.critic)
            self.buffer_keys = (*self.buffer_keys, EXPERT_KEY)

    def demonstrator(self) -> Demonstrator:
        return super().demonstrator() if self.imitation is None else self.imitation.demonstrator

    def collector_policy(self, i: int):
        if self.imitation is None:
            return self.direction_policy(i)
        return self.imitation.collector_policy(i, self.direction_policy(i))

    def pretrain(self) -> dict[str, float]:
        """The demonstrations (the family's :meth:`OffPolicyActorCritic.pretrain`), then with
        imitation ``algo.imitation.pretrain_updates`` behaviour-cloning updates on them."""
        metrics = super().pretrain()
        if self.imitation is None:
            return metrics
        im = self.config.imitation
        for _ in range(int(im.pretrain_updates) if self.ready() else 0):
            sample = self.buffer.sample()
            metrics.update(update_step(
                self.loss, self.actor_opt, self.critic_opt, self.target_updater, sample, self.buffer,
                self.config.max_grad_norm,
                actor_loss_fn=partial(self.imitation.actor_loss, rl_weight=0.0),
                forward=self.loss_forward,
            ))
            metrics["bc_error"] = self.imitation.last_bc
        return metrics

    def update(self, progress: float) -> dict[str, float]:
        sample = self.replay_sample(progress)
        self.updates += 1
        actor_loss_fn = None
        if self.imitation is not None:
            bc_weight = self.imitation.bc_weight(self.updates)
            actor_loss_fn = partial(self.imitation.actor_loss, bc_weight=bc_weight)
        elif self.residual_penalty > 0:
            actor_loss_fn = self._residual_actor_loss
        self.last_penalty = None
        metrics = update_step(self.loss, self.actor_opt, self.critic_opt, self.target_updater, sample,
                              self.buffer, self.config.max_grad_norm, actor_loss_fn=actor_loss_fn,
                              step_actor=self.updates > int(self.config.actor_start_updates),
                              forward=self.loss_forward)
        if self.imitation is not None:
            metrics["bc_error"] = self.imitation.last_bc
            metrics["bc_weight"] = bc_weight
            if self.config.imitation.q_filter:
                metrics["bc_active"] = self.imitation.last_bc_active
        metrics.update(self.residual_metrics(sample))
        return metrics

    def _residual_actor_loss(self, loss_td, batch):
        return self.residual_actor_loss(loss_td["loss_actor"], loss_td["pred_value"], batch.get("observation"))
