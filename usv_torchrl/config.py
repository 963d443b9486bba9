"""Structured (dataclass) schema of the Hydra configuration.

Registered in Hydra's ConfigStore as ``base_config``; ``conf/config.yaml`` extends it, so a typo
in a key or a wrong type fails at start with Hydra's own message (e.g.
``Key 'tua' not in 'AlgoConfig'``) instead of somewhere in the middle of a run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from usv_torchrl.envs.usv_env import USVEnvConfig


@dataclass
class NoiseConfig:
    """Exploration noise (paper Eq. 12): variance ``max(scale^2 d / (d + t), floor^2)`` at step t."""

    schedule: str = "inverse_step"  # inverse_step | constant | ou
    scale: float = 0.5
    floor: float = 0.1
    decay_steps: float = 2000.0  # t counts vectorized env steps (one per boat-batch step)
    ou_theta: float = 0.15
    ou_sigma: float = 0.2


@dataclass
class PERConfig:
    """Prioritized replay (paper Eq. 10-11). ``alpha = 0`` is uniform replay."""

    alpha: float = 0.6
    beta: float = 0.4
    beta_end: float = 1.0  # beta is annealed linearly to this over the run
    eps: float = 1e-6


@dataclass
class DQNConfig:
    """``algo.family: dqn``: the continuous action discretized to a steering x throttle grid."""

    steering_levels: int = 5  # evenly spaced in [-1, 1]
    throttle_levels: int = 3  # evenly spaced in [-1, 1]
    eps_init: float = 1.0
    eps_end: float = 0.05
    eps_decay_steps: int = 3000  # vectorized env steps (annealed linearly)
    double_dqn: bool = True
    lr: float = 1e-3


@dataclass
class CPERConfig:
    """``algo.family: cper_maddpg``: combined prioritized replay of the reconstructed CPER-MADDPG."""

    td_weight: float = 1.0  # weight of |TD error| in the priority
    reward_weight: float = 0.5  # weight of |reward| in the priority
    recency_weight: float = 0.5  # weight of the recency term in the priority
    recent_fraction: float = 0.25  # share of each batch taken from the newest transitions


@dataclass
class TD3Config:
    """``algo.family: td3``: TorchRL's TD3Loss (twin critics, target smoothing, delayed actor)."""

    policy_noise: float = 0.2  # std of the noise on the target action
    noise_clip: float = 0.5
    policy_delay: int = 2  # critic steps per actor step (and target update)


@dataclass
class ImitationConfig:
    """DDPG/TD3 with a demonstrator (the generalist): the planner + tracker of
    ``usv_torchrl.planning.path_follower`` labels every state the boats visit with its action
    (DAgger-style labels), and the actor loss adds a behaviour-cloning term (TD3+BC-style:
    ``rl_weight * (-Q / mean|Q|) + bc_weight * |pi(s) - a_expert|^2``). Training maps only: the
    actor itself sees nothing but its observation, so it plans alone on maps it never saw.
    """

    enabled: bool = False
    demo_frames: int = 0  # demonstrator transitions put into the buffer before training
    demo_noise: float = 0.3  # std of the Gaussian noise on the executed demo actions (labels stay clean)
    pretrain_updates: int = 0  # updates on the demonstrations (BC + critic TD) before training
    bc_weight: float = 1.0
    rl_weight: float = 1.0  # 0: pure behaviour cloning (DAgger)
    margin: float = 0.4  # obstacles grown by this for the demonstrator's plans (m)
    lookahead: float = 1.5  # pure-pursuit lookahead (m)


@dataclass
class ResidualConfig:
    """The actor as the potential-field controller plus a learned correction (``agents/residual.py``)."""

    enabled: bool = False
    scale: float = 1.0  # the correction is scale * tanh(MLP): 1.0 can undo any prior action
    # > 0: actor loss -Q / mean|Q| + penalty * mean(tanh(MLP)^2): stay near the controller
    # unless the critic says otherwise (the TD3+BC form, with the controller as the reference).
    penalty: float = 0.0
    # gains of the potential field (``PotentialFieldPolicy`` keyword arguments); empty: its defaults
    prior_gains: dict[str, float] = field(default_factory=dict)


@dataclass
class AlgoConfig:
    name: str = "improved_ddpg"
    label: str = "Improved DDPG"
    family: str = "ddpg"  # ddpg | td3 | dqn | cper_maddpg: which learner (usv_torchrl/algorithms/)
    collectors: int = 2  # 2: bidirectional search (start->goal and goal->start); 1: start only
    actor_hidden: list[int] = field(default_factory=lambda: [128, 128])
    critic_hidden: list[int] = field(default_factory=lambda: [128, 128])
    activation: str = "relu"
    actor_lr: float = 1e-4
    critic_lr: float = 1e-3
    weight_decay: float = 0.0
    gamma: float = 0.99
    tau: float = 0.005
    batch_size: int = 256
    buffer_size: int = 200_000
    warmup_frames: int = 2_000  # random-policy frames before the first update
    updates_per_frame: float = 1.0  # gradient updates per collected frame (UTD ratio)
    max_grad_norm: Optional[float] = None
    actor_start_updates: int = 0  # critic-only updates first (the actor waits for a useful critic)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    per: PERConfig = field(default_factory=PERConfig)
    dqn: DQNConfig = field(default_factory=DQNConfig)
    cper: CPERConfig = field(default_factory=CPERConfig)
    td3: TD3Config = field(default_factory=TD3Config)
    imitation: ImitationConfig = field(default_factory=ImitationConfig)
    residual: ResidualConfig = field(default_factory=ResidualConfig)


@dataclass
class EnvConfig(USVEnvConfig):
    """Every option of ``USVEnv`` (``usv_torchrl.envs.USVEnvConfig``), plus the batch layout.

    ``direction`` is set per collector and ``shaping_gamma`` from ``algo.gamma`` by
    ``make_environment``. Training defaults that differ from the simulator's are set here.
    """

    num_envs: int = 16  # boats per collector
    steps_per_batch: int = 8  # env steps per collector batch (frames_per_batch = num_envs * steps)
    # Training keeps the boat under way: a boat that may stop learns to stop in front of
    # obstacles (a DDPG local optimum we measured); USVEnv itself defaults to the paper's [0, 1].
    min_speed: float = 0.2
    max_steps: int = 150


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


@dataclass
class TrainConfig:
    scenario: Any = MISSING  # a scenario mapping (conf/scenario/*.yaml)
    scenario_file: Optional[str] = None  # any user scenario file; overrides `scenario`
    algo: AlgoConfig = field(default_factory=AlgoConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    checkpoint: CheckpointConfig = field(default_factory=CheckpointConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    seed: int = 0
    device: str = "cpu"
    episodes: int = 1000  # training episodes (both collectors, after warm-up)
    frames: Optional[int] = None  # optional frame budget; the run stops at whichever comes first
    logger: str = "csv"  # csv | tensorboard | none
    progress: bool = True  # progress bar (off automatically when CI=true)
    threads: Optional[int] = None  # torch threads (default: torch's choice)
    resume: Optional[str] = None  # a run directory or checkpoint to continue
    run_dir: Optional[str] = None  # default: Hydra's output directory


@dataclass
class SuiteConfig:
    """``evaluate suite.n_maps=N``: N generated held-out maps (``random_scenarios`` arguments)."""

    n_maps: int = 0  # 0: off
    seed: int = 2026  # maps are named heldout_<seed>_<i>
    size: list[float] = field(default_factory=lambda: [20.0, 20.0])
    n_obstacles: list[int] = field(default_factory=lambda: [20, 40])  # inclusive [lo, hi] per map
    kinds: list[str] = field(default_factory=lambda: ["circle", "rect", "triangle"])
    radius_range: list[float] = field(default_factory=lambda: [0.4, 1.5])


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
    device: str = "cpu"
    out_dir: Optional[str] = None  # default: Hydra's output directory


def register_configs() -> None:
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=TrainConfig)
    cs.store(name="base_evaluate", node=EvaluateConfig)


ENV_RUNTIME_KEYS = ("num_envs", "steps_per_batch")


def env_options(env_cfg) -> dict:
    """The ``USVEnv`` keyword options from an ``EnvConfig`` (or its DictConfig)."""
    from omegaconf import OmegaConf

    d = OmegaConf.to_container(env_cfg, resolve=True) if not isinstance(env_cfg, dict) else dict(env_cfg)
    return {k: v for k, v in d.items() if k not in ENV_RUNTIME_KEYS}
