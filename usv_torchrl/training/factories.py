"""Small factories that build every piece of a run from its config, usable without Hydra's app.

In the style of TorchRL's ``sota-implementations/ddpg/utils.py``: each ``make_*`` here reads the
config (``cfg``) and calls the ``build_*`` function that takes plain arguments
(``usv_torchrl.agents``, ``usv_torchrl.algorithms.replay``, ``usv_torchrl.algorithms.loss``). The
pieces of one DDPG step, on 4 boats per collector (``tests/test_replay_loss.py`` runs this)::

    >>> from usv_torchrl.training.factories import (
    ...     load_config, load_scenario, make_collectors, make_ddpg_agent, make_environment, make_exploration,
    ...     make_loss_module, make_optimizer, make_replay_buffer)
    >>> from usv_torchrl.algorithms.loss import update_step
    >>> cfg = load_config(overrides=["env.num_envs=4", "env.steps_per_batch=4", "algo.warmup_frames=0"])
    >>> scenario = load_scenario(cfg)  # conf/scenario/paper_20x20.yaml
    >>> envs = [make_environment(cfg, scenario, direction=d) for d in ("forward", "backward")]
    >>> actor, critic = make_ddpg_agent(cfg, envs[0])
    >>> policy = make_exploration(cfg, actor, envs[0])  # the actor + the noise of algo.noise
    >>> collectors = make_collectors(cfg, policy, scenario, envs=envs)  # forward and backward boats
    >>> buffer = make_replay_buffer(cfg)
    >>> for collector in collectors:
    ...     _ = buffer.extend(next(iter(collector)).reshape(-1))
    >>> len(buffer)  # 2 collectors x 4 boats x 4 steps
    32
    >>> loss, target_updater = make_loss_module(cfg, actor, critic)
    >>> actor_opt, critic_opt = make_optimizer(cfg, loss)
    >>> sorted(update_step(loss, actor_opt, critic_opt, target_updater, buffer.sample(), buffer))
    ['loss_actor', 'loss_value', 'q_value', 'td_abs_error']
    >>> for collector in collectors:
    ...     collector.shutdown()

``usv_torchrl.algorithms.make_algorithm(cfg, envs)`` builds the same for any learner family.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector

from usv_torchrl.agents import build_ddpg_agent, build_exploration_policy
from usv_torchrl.algorithms.loss import build_loss_module, build_optimizers, build_target_updater
from usv_torchrl.algorithms.replay import build_replay_buffer
from usv_torchrl.config import env_options, register_configs
from usv_torchrl.envs.usv_env import USVEnv
from usv_torchrl.errors import ConfigError
from usv_torchrl.resources import conf_dir
from usv_torchrl.scenario import Scenario
from usv_torchrl.training.map_pool import generator_config, is_generated, map_pool, validation_maps

CONF_DIR = conf_dir()
#: Search directions, in collector order: boats from the start to the goal, and back.
DIRECTIONS = ("forward", "backward")


def load_config(config_name: str = "config", overrides: Sequence[str] = ()) -> DictConfig:
    """Compose the Hydra config from ``conf/`` (as the CLI would) without running an app."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    register_configs()
    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name=config_name, overrides=list(overrides))


def load_scenario(cfg: DictConfig) -> Scenario:
    """The run's scenario: ``scenario_file`` if given, else the composed ``scenario`` group."""
    if cfg.get("scenario_file"):
        return Scenario.from_yaml(cfg.scenario_file)
    data = OmegaConf.to_container(cfg.scenario, resolve=True)
    name = data.get("name", "scenario") if isinstance(data, dict) else "scenario"
    if isinstance(data, dict) and "generator" in data:
        raise ValueError(f"conf/scenario/{name}.yaml describes generated maps, not one map: use load_map_pool(cfg)")
    return Scenario.from_dict(data, source=f"conf/scenario/{name}.yaml")


def load_map_pool(cfg: DictConfig):
    """For a generated scenario (``scenario=random``): ``(pool, held_out, generator_config)``.

    ``pool`` is what training resets draw from (ordered easy to hard), ``held_out`` the
    ``eval.suite_maps`` maps of the periodic evaluations. ``None`` for a fixed-map run.
    """
    generated = _generated_scenario(cfg)
    if generated is None:
        return None
    gen, name = generated
    return map_pool(gen, name=name, env_options=env_options(cfg.env)), load_validation_maps(cfg), gen


def load_validation_maps(cfg: DictConfig):
    """The ``held_out`` maps of :func:`load_map_pool` alone (no pool is built); ``None`` for a fixed-map run."""
    generated = _generated_scenario(cfg)
    if generated is None:
        return None
    gen, name = generated
    return validation_maps(gen, int(cfg.eval.suite_maps), name=f"{name}_heldout")


def _generated_scenario(cfg: DictConfig):
    """``(generator_config, name)`` of a generated scenario; ``None`` for a fixed-map run."""
    if cfg.get("scenario_file"):
        return None
    data = OmegaConf.to_container(cfg.scenario, resolve=True)
    if not is_generated(data):
        return None
    name = data.get("name", "random")
    return generator_config(data, source=f"conf/scenario/{name}.yaml"), name


def make_environment(
    cfg: DictConfig,
    scenario: Scenario | Sequence[Scenario],
    direction: str = "forward",
    num_envs: int | None = None,
    **overrides: Any,
) -> USVEnv:
    """A batched ``USVEnv`` with the run's env options, its boats going ``direction`` (one env per
    collector: ``"forward"``, ``"backward"``; ``"both"`` alternates). ``overrides`` replace options."""
    options = env_options(cfg.env)
    options.update(overrides)
    n = int(num_envs if num_envs is not None else cfg.env.num_envs)
    return USVEnv(scenario, batch_size=[n], device=cfg.device, direction=direction, **options)


def make_ddpg_agent(cfg: DictConfig, env: USVEnv):
    """Actor (tanh-bounded MLP) and critic Q(s, a) sized for ``env`` (``algo.*_hidden``, ``activation``)."""
    return build_ddpg_agent(
        env.observation_dim,
        env.action_spec,
        actor_hidden=tuple(cfg.algo.actor_hidden),
        critic_hidden=tuple(cfg.algo.critic_hidden),
        activation=cfg.algo.activation,
        device=cfg.device,
    )


def make_exploration(cfg: DictConfig, actor, env: USVEnv):
    """The collectors' policy: actor + the exploration noise of ``algo.noise`` (``policy[-1]``)."""
    n = cfg.algo.noise
    return build_exploration_policy(
        actor, env.action_spec, schedule=n.schedule, scale=n.scale, floor=n.floor,
        decay_steps=n.decay_steps, ou_theta=n.ou_theta, ou_sigma=n.ou_sigma,
    )


def make_collectors(cfg: DictConfig, policy, scenario: Scenario,
                    envs: Sequence[USVEnv] | None = None) -> list[Collector]:
    """One collector per search direction: boats from the start to the goal, and (with
    ``algo.collectors: 2``) boats from the goal to the start. All share ``policy`` by reference,
    so every gradient step is seen by both at once (in-process collectors: no weight copies).
    ``policy`` may also be a list with one policy per collector.
    """
    k = int(cfg.algo.collectors)
    if k not in (1, 2):
        raise ConfigError(f"algo.collectors must be 1 or 2, got {k}")
    if envs is None:
        envs = [make_environment(cfg, scenario, direction=d) for d in DIRECTIONS[:k]]
    frames_per_batch = int(cfg.env.num_envs) * int(cfg.env.steps_per_batch)
    warmup = int(cfg.algo.warmup_frames) // k
    policies = list(policy) if isinstance(policy, (list, tuple)) else [policy] * len(envs)
    return [
        Collector(
            env,
            pol,
            frames_per_batch=frames_per_batch,
            total_frames=-1,
            init_random_frames=warmup if warmup > 0 else None,
            auto_register_policy_transforms=False,
            device=cfg.device,
        )
        for env, pol in zip(envs, policies)
    ]


def make_replay_buffer(cfg: DictConfig):
    """The one prioritized buffer both collectors write into (``algo.per``; ``alpha = 0``: uniform)."""
    p = cfg.algo.per
    return build_replay_buffer(
        size=int(cfg.algo.buffer_size), batch_size=int(cfg.algo.batch_size),
        alpha=float(p.alpha), beta=float(p.beta), eps=float(p.eps), device=cfg.device,
    )


def make_loss_module(cfg: DictConfig, actor, critic):
    """``DDPGLoss`` (target actor and critic, TD(0) with ``algo.gamma``) and its ``SoftUpdate(algo.tau)``."""
    loss = build_loss_module(actor, critic, gamma=float(cfg.algo.gamma))
    return loss, build_target_updater(loss, tau=float(cfg.algo.tau))


def make_optimizer(cfg: DictConfig, loss):
    """Adam for the actor and for the critic, over disjoint parameter sets (``algo.*_lr``)."""
    return build_optimizers(loss, cfg.algo.actor_lr, cfg.algo.critic_lr, weight_decay=cfg.algo.weight_decay)


def make_logger(cfg: DictConfig, run_dir: Path):
    """A TorchRL logger writing under ``run_dir/logs`` (``logger: csv | tensorboard | none``)."""
    from torchrl.record.loggers import CSVLogger

    kind = cfg.logger
    if kind == "none":
        return None
    if kind == "csv":
        return CSVLogger(exp_name="logs", log_dir=str(run_dir))
    if kind == "tensorboard":
        try:
            from torchrl.record.loggers import TensorboardLogger
        except ImportError as err:  # pragma: no cover - depends on the extra
            raise ConfigError("logger=tensorboard needs `pip install -e .[tensorboard]`") from err
        return TensorboardLogger(exp_name="logs", log_dir=str(run_dir))
    raise ConfigError(f"logger must be one of csv, tensorboard, none; got {kind!r}")

