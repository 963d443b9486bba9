"""Learning from a demonstrator: DAgger-style labels and a behaviour-cloning term for DDPG.

The demonstrator (:class:`Demonstrator`) is the classical stack of
``usv_torchrl.controllers.path_follower`` (shortest path on the grown map + pure pursuit), which
knows the whole training map. It is used three ways:

1. demonstrations (``algo.imitation.demo_frames``, any DDPG-family learner, with or without the
   rest): before training, its (noise-perturbed) rollouts fill the replay buffer in place of the
   random warm-up, rewards and all (DDPGfD, Vecerik et al. 2017: demonstrations in a prioritized
   buffer, learnt from by the critic like any transition; noise injection widens the states they
   cover). Alone, this is still plain DDPG/TD3: the actor learns from the critic only;
2. labels (``algo.imitation.enabled``): every state the collectors visit during training gets the
   demonstrator's action under ``"expert_action"`` (DAgger: the learner's own states, the expert's answers);
3. the actor loss: ``rl_weight * (-Q(s, pi(s)) / mean|Q|) + bc_weight * |pi(s) - a_expert|^2``
   (the normalised form of TD3+BC, Fujimoto & Gu 2021), on every sampled batch; with
   ``bc_decay_updates`` the cloning weight falls linearly to ``bc_final_weight`` over that many
   updates, after which the critic drives the actor (the demonstrator as a teacher early in the
   run, as in Nair et al. 2018, not as the final policy).

Improved DDPG's default uses all three, the cloning weight falling from 1 to a floor of 0.01 over
the first 4000 of its 8064 updates (``DDPGAlgoConfig``). The critic learns from the rewards as in
plain DDPG. At test time the actor runs alone, on its observation only: nothing of the
demonstrator or of the map is left.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential

from usv_torchrl.controllers.path_follower import PathFollowerPolicy
from usv_torchrl.controllers.rollout import RolloutPlanner
from usv_torchrl.controllers.velocity_obstacle import VelocityObstaclePolicy
from usv_torchrl.envs.usv_env import USVEnv
from usv_torchrl.errors import ConfigError
from usv_torchrl.planning.route import planned_paths

EXPERT_KEY = "expert_action"
#: the demonstrators ``algo.imitation.demonstrator`` names
DEMONSTRATORS = ("path_follower", "vo_rollout")


@dataclass
class ImitationConfig:
    """``algo.imitation`` of the DDPG family. ``demo_frames`` alone: the planner + tracker of
    ``usv_torchrl.controllers.path_follower`` sails that many transitions into the buffer before
    training (the improved DDPG default: 4000, in place of the random warm-up; TD3 takes these
    alone). ``enabled`` adds the rest (DDPG only; on in improved DDPG's default): it labels every
    state the boats visit with its action (DAgger-style labels), and the actor loss adds a
    behaviour-cloning term (TD3+BC-style: ``rl_weight * (-Q / mean|Q|) + bc_weight * |pi(s) -
    a_expert|^2``), whose weight ``bc_decay_updates`` lets fall to ``bc_final_weight`` (the
    default: to 0.01 over 4000 updates). Training maps only: the actor itself sees nothing but its
    observation, so it plans alone on maps it never saw.
    """

    enabled: bool = False
    demo_frames: int = 0  # demonstrator transitions put into the buffer before training (not in `frames`)
    # each collector's share of demo_frames, in collector order (origin, goal); null: equal shares
    demo_split: Optional[list[float]] = None
    demo_noise: float = 0.3  # std of the Gaussian noise on the executed demo actions (labels stay clean)
    pretrain_updates: int = 0  # updates on the demonstrations (BC + critic TD) before training
    bc_weight: float = 1.0
    # the cloning weight falls linearly from bc_weight to bc_final_weight over this many gradient
    # updates, and keeps that (null: bc_weight throughout)
    bc_decay_updates: Optional[int] = None
    # the weight bc_decay_updates ends at and keeps (0: the actor is left to the critic alone)
    bc_final_weight: float = 0.0
    rl_weight: float = 1.0  # 0: pure behaviour cloning (DAgger)
    # clone only where the critic rates the demonstrator's action above the actor's,
    # Q(s, a_expert) > Q(s, pi(s)) (the Q-filter of Nair et al. 2018); false: on every sample
    q_filter: bool = False
    margin: float = 0.4  # obstacles grown by this for the demonstrator's plans (m)
    lookahead: float = 1.5  # pure-pursuit lookahead (m)
    # path_follower: the planner + tracker (it knows the map); vo_rollout: the VO planner over ground
    # with look-ahead in a model of the env (usv_torchrl/controllers/rollout.py; needs vessel slots)
    demonstrator: str = "path_follower"


class NoisyExpert(TensorDictModuleBase):
    """Acts with the labelled expert action plus clipped Gaussian noise (the label stays clean)."""

    in_keys = [EXPERT_KEY]
    out_keys = ["action"]

    def __init__(self, noise: float) -> None:
        super().__init__()
        if noise < 0:
            raise ConfigError(f"algo.imitation.demo_noise must be >= 0, got {noise!r}")
        self.noise = float(noise)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        a = td.get(EXPERT_KEY)
        td.set("action", (a + self.noise * torch.randn_like(a)).clamp(-1.0, 1.0))
        return td


def demo_shares(split, n_collectors: int) -> list[float]:
    """Each collector's share of the demonstrations (``algo.imitation.demo_split``, normalised; None:
    equal shares). ``ConfigError`` unless ``split`` has one share >= 0 per collector, summing above 0."""
    if split is None:
        return [1.0 / n_collectors] * n_collectors
    shares = [float(x) for x in split]
    if len(shares) != n_collectors or any(not x >= 0 for x in shares) or not sum(shares) > 0:
        raise ConfigError(f"algo.imitation.demo_split must be {n_collectors} shares >= 0 (one per "
                          f"collector: origin, goal) with a positive sum, got {list(split)!r}")
    return [x / sum(shares) for x in shares]


class Demonstrator:
    """The planner + tracker of a run's training maps: labels states, and sails demonstrations."""

    def __init__(self, imitation_cfg: ImitationConfig, envs: list[USVEnv]) -> None:
        self.cfg = imitation_cfg
        self.shares = demo_shares(imitation_cfg.demo_split, len(envs))  # checked before any planning
        self.kind = imitation_cfg.demonstrator
        if self.kind not in DEMONSTRATORS:
            raise ConfigError(f"algo.imitation.demonstrator must be one of {', '.join(DEMONSTRATORS)}, "
                              f"got {self.kind!r}")
        if self.kind == "vo_rollout" and not envs[0].k_vessels:
            raise ConfigError("algo.imitation.demonstrator=vo_rollout needs vessel slots in the "
                              "observation (env.k_vessels > 0)")
        # Every env of a run holds the same maps (one pool): plan them once.
        self.paths = planned_paths(envs[0].scenarios, margin=float(imitation_cfg.margin)) \
            if self.kind == "path_follower" else None

    def labeller(self, env: USVEnv) -> TensorDictModuleBase:
        """The module that writes the demonstrator's action for ``env``'s boats under ``"expert_action"``."""
        if self.kind == "vo_rollout":
            base = VelocityObstaclePolicy.from_env(env, current_aware=env.config.observe_current)
            return RolloutPlanner(env, base, out_key=EXPERT_KEY)
        return PathFollowerPolicy.from_env(env, paths=self.paths, lookahead=float(self.cfg.lookahead),
                                           out_key=EXPERT_KEY)

    @torch.no_grad()
    def demonstrations(self, envs: list[USVEnv], frames: int, keys) -> list[TensorDict]:
        """About ``frames`` demonstrator transitions (split over the envs' directions): one ``[N, T]``
        rollout per env, as a collector yields it (so the buffer stores them as it stores collected ones)."""
        if len(envs) != len(self.shares):
            raise ValueError(f"{len(envs)} envs for the {len(self.shares)} collectors this demonstrator was built for")
        out = []
        for i, env in enumerate(envs):
            per_env = max(1, int(int(frames) * self.shares[i]))
            # A separate env instance: the collectors' envs (and their carried observations) stay as they are.
            demo_env = USVEnv(env.scenarios, batch_size=env.batch_size, device=env.device, **env.options())
            demo_env.set_seed(10_000 + i)
            steps = max(1, per_env // env.batch_size[0])
            policy = TensorDictSequential(self.labeller(demo_env), NoisyExpert(float(self.cfg.demo_noise)))
            td = demo_env.rollout(steps, policy, break_when_any_done=False)
            out.append(td.select(*keys, strict=False))
        return out


class Imitation:
    """The demonstrator's labels on the collected states, and the imitation-regularised actor loss."""

    def __init__(self, imitation_cfg: ImitationConfig, envs: list[USVEnv], actor, critic=None,
                 demonstrator: Demonstrator | None = None) -> None:
        self.cfg = imitation_cfg
        self.actor = actor
        self.critic = critic  # Q(s, a): the Q-filter's judge (the loss's online critic)
        if imitation_cfg.q_filter and critic is None:
            raise ValueError("algo.imitation.q_filter needs the critic")
        if float(imitation_cfg.bc_weight) < 0 or float(imitation_cfg.rl_weight) < 0:
            raise ConfigError("algo.imitation.bc_weight and rl_weight must be >= 0")
        final = float(imitation_cfg.bc_final_weight)
        if not 0 <= final <= float(imitation_cfg.bc_weight):
            raise ConfigError(f"algo.imitation.bc_final_weight must be in [0, bc_weight = "
                              f"{float(imitation_cfg.bc_weight)!r}], got {imitation_cfg.bc_final_weight!r}")
        decay = imitation_cfg.bc_decay_updates
        if decay is not None and not int(decay) > 0:
            raise ConfigError(f"algo.imitation.bc_decay_updates must be a number of updates > 0 or null, got {decay!r}")
        self.demonstrator = demonstrator or Demonstrator(imitation_cfg, envs)
        self.labellers = [self.demonstrator.labeller(env) for env in envs]

    def collector_policy(self, i: int, policy: TensorDictModuleBase) -> TensorDictSequential:
        """Collector ``i``'s policy: label the state with the expert's action, then act with ``policy``."""
        return TensorDictSequential(self.labellers[i], policy)

    def bc_weight(self, updates: int) -> float:
        """The cloning weight at update number ``updates`` (1 for the first): ``bc_weight``, or with
        ``bc_decay_updates`` D, from ``w0 = bc_weight`` to ``w1 = bc_final_weight``:
        ``w1 + (w0 - w1) * max(0, 1 - (updates - 1) / D)``."""
        decay = self.cfg.bc_decay_updates
        if decay is None:
            return float(self.cfg.bc_weight)
        start, final = float(self.cfg.bc_weight), float(self.cfg.bc_final_weight)
        return final + (start - final) * max(0.0, 1.0 - (int(updates) - 1) / int(decay))

    def actor_loss(self, loss_td: TensorDictBase, batch: TensorDictBase,
                   rl_weight: float | None = None, bc_weight: float | None = None) -> torch.Tensor:
        """``rl_weight * loss_actor / mean|Q| + bc_weight * mean |pi(s) - a_expert|^2``; with
        ``q_filter`` the squared error counts only on the samples where ``Q(s, a_expert) > Q(s,
        pi(s))`` (the mean is still over the whole batch; ``last_bc_active`` is that share)."""
        rl = float(self.cfg.rl_weight) if rl_weight is None else float(rl_weight)
        pred = self.actor(batch.select("observation").clone(False)).get("action")
        expert = batch.get(EXPERT_KEY)
        sq_error = (pred - expert).pow(2).sum(-1)
        if self.cfg.q_filter:
            keep = self.expert_preferred(batch.get("observation"), pred.detach(), expert)
            self.last_bc_active = float(keep.float().mean())
            sq_error = sq_error * keep
        bc = sq_error.mean()
        total = (float(self.cfg.bc_weight) if bc_weight is None else float(bc_weight)) * bc
        if rl > 0:
            q_scale = loss_td["pred_value"].detach().abs().mean().clamp_min(1e-3)
            total = total + rl * loss_td["loss_actor"] / q_scale
        self.last_bc = float(bc.detach())
        return total

    @torch.no_grad()
    def expert_preferred(self, observation: torch.Tensor, action: torch.Tensor,
                         expert: torch.Tensor) -> torch.Tensor:
        """Boolean mask over the batch: the critic's ``Q(s, expert) > Q(s, action)``."""
        both = TensorDict({"observation": torch.cat([observation, observation]),
                           "action": torch.cat([expert, action])}, batch_size=[2 * observation.shape[0]])
        q = self.critic(both).get("state_action_value").squeeze(-1)
        q_expert, q_actor = q.chunk(2)
        return q_expert > q_actor
