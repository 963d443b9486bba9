"""Structured (dataclass) schema of the Hydra configuration.

Registered in Hydra's ConfigStore as ``base_config``; ``conf/config.yaml`` extends it, so a typo
in a key or a wrong type fails at start with Hydra's own message (e.g.
``Key 'tua' not in 'DDPGAlgoConfig'``) instead of somewhere in the middle of a run. The ``algo``
node is typed by the family schema its preset extends: the schemas live beside their learners in
``usv_torchrl/algorithms/`` (the base and the preset rule: ``usv_torchrl.algorithms.base.AlgoConfig``)
and :func:`register_configs` stores them in the ``algo`` group.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

from usv_torchrl.algorithms import algorithm_schemas
from usv_torchrl.algorithms.base import AlgoConfig
from usv_torchrl.envs.usv_env import USVEnvConfig
from usv_torchrl.errors import ConfigError


@dataclass
class EnvConfig(USVEnvConfig):
    """Every option of ``USVEnv`` (``usv_torchrl.envs.USVEnvConfig``), plus the batch layout.

    Nothing here is overwritten later. The search direction is no key: it is per collector, the
    ``direction`` argument of ``make_environment`` (``algo.collectors`` says how many). The reward's
    ``shaping_gamma`` is ``${algo.gamma}`` in ``conf/config.yaml`` (the shaping discounts as the
    learner does), so ``env_options(cfg.env)`` carries it, and ``env.shaping_gamma=...`` sets it.
    Training defaults that differ from the simulator's are set here.
    """

    num_envs: int = 16  # boats per collector
    steps_per_batch: int = 8  # env steps per collector batch (frames_per_batch = num_envs * steps)
    # Training keeps the boat under way: a boat that may stop learns to stop in front of
    # obstacles (a DDPG local optimum we measured); USVEnv itself defaults to the paper's [0, 1].
    min_speed: float = 0.2
    max_steps: int = 150
    # The paper's terms with other weights (RESULTS.md "A learner that drives"): with heading 5 and
    # step cost -0.1 the heading term is ~90% of an arrival's return, a hit costs about one metre
    # of progress, and the greedy boat orbits beside the goal; with 1 and -0.3 a hit is worth 12%
    # of an arrival instead of 57%. USVEnv keeps the paper's weights as its own defaults.
    heading_weight: float = 1.0
    step_cost: float = -0.3


@dataclass
class EvalConfig:
    interval_episodes: int = 50  # greedy evaluation every this many training episodes
    meet_radius: float = 1.0  # forward and backward greedy paths join within this distance (m)
    max_steps: Optional[int] = None  # default: env.max_steps
    # Generated-map runs (scenario=random): held-out maps of each periodic evaluation, and the
    # success rate at which an evaluation counts as "solved" for the convergence report.
    suite_maps: int = 50
    suite_success_target: float = 0.95


@dataclass
class CurriculumConfig:
    """Generated-map runs: resets draw from the easiest (fewest obstacles) part of the pool first."""

    start_fraction: float = 1.0  # share of the pool drawn from at the start (1.0: no curriculum)
    ramp: float = 0.5  # fraction of the run over which the share grows to the whole pool


@dataclass
class CheckpointConfig:
    interval_episodes: int = 200
    save_buffer: bool = False
    # checkpoints/best.pt: the state at the best evaluation so far (training/schedule.py
    # BestEvaluation: the forward boat alone arrives, then the shortest forward path); last.pt
    # stays the state at the end of the run, and eval.json reports the final evaluation.
    keep_best: bool = True


@dataclass
class TrainConfig:
    scenario: Any = MISSING  # a scenario mapping (conf/scenario/*.yaml)
    scenario_file: Optional[str] = None  # any user scenario file; overrides `scenario`
    algo: AlgoConfig = field(default_factory=AlgoConfig)  # typed by its preset's family schema
    env: EnvConfig = field(default_factory=EnvConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    checkpoint: CheckpointConfig = field(default_factory=CheckpointConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    seed: int = 0
    device: str = "cpu"
    episodes: int = 100_000  # training episodes (both collectors, after warm-up): a cap; the frame budget ends the run
    frames: Optional[int] = 16_000  # frame budget (warm-up included); the run stops at whichever comes first
    logger: str = "csv"  # csv | tensorboard | none
    progress: bool = True  # progress bar (off automatically when CI=true)
    threads: Optional[int] = None  # torch threads (default: torch's choice)
    resume: Optional[str] = None  # a run directory or checkpoint to continue
    trust_checkpoint: bool = False  # resume= may load a file that runs code (README "Sharing models safely")
    run_dir: Optional[str] = None  # default: Hydra's output directory


@dataclass
class SuiteConfig:
    """``evaluate suite=<name>``: a held-out suite, ``conf/suite/<name>.yaml`` (``docs/metrics.md``).

    Either shipped scenario files (``files``: a folder relative to ``usv_torchrl.resources.conf_dir()``,
    ``suites/<name>``) or ``n_maps`` generated maps (``generator``: ``obstacles``, the maps of
    ``random_scenarios``; ``traffic``, the same with ``random_traffic``'s vessels; ``currents``, with
    ``random_current``'s vortices). The default, ``conf/suite/generated.yaml`` (generator
``obstacles``), is off until ``suite.n_maps=N``. A shipped suite's file needs only ``name`` and
``files``.
    """

    name: str = "generated"
    files: Optional[str] = None  # a shipped suite's scenario folder (files: suites/<name>)
    # obstacles | traffic | currents; None here so that a shipped suite's file needs only name and files
    generator: Optional[str] = None
    n_maps: int = 0  # 0: off
    seed: int = 2026  # maps are named <prefix>_<seed>_<i> (heldout, traffic, currents)
    size: list[float] = field(default_factory=lambda: [20.0, 20.0])
    n_obstacles: list[int] = field(default_factory=lambda: [20, 40])  # inclusive [lo, hi] per map
    kinds: list[str] = field(default_factory=lambda: ["circle", "rect", "triangle"])
    radius_range: list[float] = field(default_factory=lambda: [0.4, 1.5])
    traffic: Optional[dict[str, Any]] = None  # generator=traffic: random_traffic's keyword arguments
    current: Optional[dict[str, Any]] = None  # generator=currents: random_current's keyword arguments
    # the rollout length the suite's maps need (real waters: km-long paths); max_steps= overrides it
    max_steps: Optional[int] = None
    # the planned route's margin from the grown obstacles for route-guided policies on these maps
    # (None: the policy's own, 0.4 m for apf_route and the generalists); guidance_margin= overrides it
    guidance_margin: Optional[float] = None


@dataclass
class EvaluateConfig:
    # a checkpoint .pt (or a run directory holding checkpoints/last.pt), an exported actor file,
    # or one of the built-in planners: apf (potential field), shortest_path (the reference)
    checkpoint: str = MISSING
    scenario_file: Optional[str] = None  # default: the scenario the checkpoint was trained on
    scenario_dir: Optional[str] = None  # evaluate on every *.yaml in this directory
    suite: SuiteConfig = field(default_factory=SuiteConfig)
    k_nearest: Optional[int] = None  # checkpoint=apf only: obstacles it observes (default 8)
    meet_radius: Optional[float] = None
    max_steps: Optional[int] = None
    # route-guided policies (apf_route, the generalists): the planned route's margin from the grown
    # obstacles (default: the suite's guidance_margin, else the policy's own)
    guidance_margin: Optional[float] = None
    device: str = "cpu"
    out_dir: Optional[str] = None  # default: Hydra's output directory
    trust_checkpoint: bool = False  # checkpoint= may load a file that runs code (README "Sharing models safely")


def register_configs() -> None:
    """Store the schemas in Hydra's ConfigStore: ``base_config``, ``base_evaluate`` and, in the ``algo``
    group, one schema per learner family (``ddpg_config``, ...), which the ``conf/algo`` presets extend."""
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=TrainConfig)
    cs.store(name="base_evaluate", node=EvaluateConfig)
    for name, schema in algorithm_schemas().items():
        cs.store(group="algo", name=name, node=schema)


#: Keys of ``env`` that are not ``USVEnv`` options: a collector's batch layout.
ENV_RUNTIME_KEYS = ("num_envs", "steps_per_batch")


def env_options(env_cfg) -> dict:
    """The ``USVEnv`` keyword options from an ``EnvConfig`` (or its DictConfig, or a saved dict).

    ``env.direction`` is refused here too: the schema rejects ``env.direction=...``, but Hydra's
    ``+env.direction=...`` adds keys past it, and the value would be replaced per collector.
    """
    d = OmegaConf.to_container(env_cfg, resolve=True) if not isinstance(env_cfg, dict) else dict(env_cfg)
    if "direction" in d:
        raise ConfigError(
            f"env.direction={d['direction']} is not an option: every collector sets its own search direction "
            "(algo.collectors=1: start -> goal; 2: also goal -> start)"
        )
    return {k: v for k, v in d.items() if k not in ENV_RUNTIME_KEYS}
