"""The TD3 family (``algo.family: td3``): TorchRL's ``TD3Loss`` behind the DDPG family's interface.

TD3 (Fujimoto et al. 2018) adds to DDPG the three changes that make it robust on harder task
distributions: twin critics with the minimum in the target (less over-estimation), target
policy smoothing (clipped noise on the target action) and delayed actor updates. Everything
else is the DDPG family's: the same networks, exploration noise, prioritized buffer (priority
``|delta|``, the larger of the two critics' errors) and soft target updates.

What TorchRL 0.15's ``TD3Loss`` does, which :meth:`TD3Algorithm.update` relies on: it returns
``loss_actor`` (``-Q1(s, pi(s))`` through a detached copy of the critics) and ``loss_qvalue``
(the sum over both critics), and writes the per-sample SQUARED TD error (max over the two
critics) under ``"td_error"``.
"""

from __future__ import annotations


import torch
from torch import nn
from torchrl.data import Bounded
from torchrl.objectives import SoftUpdate, TD3Loss, ValueEstimators

from usv_torchrl.agents import get_noise_module
from usv_torchrl.algorithms.base import Algorithm
from usv_torchrl.algorithms.ddpg import DDPGAlgorithm, _residual_actor, _residual_enabled
from usv_torchrl.training.factories import make_ddpg_agent, make_exploration, make_replay_buffer
from usv_torchrl.training.loss import _params_of, _trainable
from usv_torchrl.training.replay import PRIORITY_KEY, anneal_beta


def make_td3_loss(actor, critic, action_spec, gamma: float, policy_noise: float, noise_clip: float) -> TD3Loss:
    """``TD3Loss`` with twin critics, target actor and critics, and a TD(0) target."""
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"algo.gamma must be in [0, 1], got {gamma}")
    if policy_noise < 0 or noise_clip < 0:
        raise ValueError(f"algo.td3.policy_noise and noise_clip must be >= 0, got {policy_noise}, {noise_clip}")
    loss = TD3Loss(
        actor, critic, action_spec=action_spec, num_qvalue_nets=2, policy_noise=float(policy_noise),
        noise_clip=float(noise_clip), loss_function="l2", delay_actor=True, delay_qvalue=True,
        use_prioritized_weights="auto",
    )
    loss.make_value_estimator(ValueEstimators.TD0, gamma=float(gamma))
    return loss


class TD3Algorithm(Algorithm):
    def __init__(self, cfg, envs) -> None:
        super().__init__(cfg, envs)
        algo = cfg.algo
        self.actor, critic = make_ddpg_agent(cfg, envs[0])
        if _residual_enabled(algo):
            self.actor = _residual_actor(algo, envs[0].observation_dim, envs[0].options(), cfg.device)
        self.policy = make_exploration(cfg, self.actor, envs[0])
        self.noise = get_noise_module(self.policy)
        self.buffer = make_replay_buffer(cfg)
        spec = envs[0].action_spec
        self.loss = make_td3_loss(self.actor, critic, Bounded(spec.space.low[0], spec.space.high[0], shape=(2,)),
                                  float(algo.gamma), float(algo.td3.policy_noise), float(algo.td3.noise_clip))
        self.target_updater = SoftUpdate(self.loss, tau=float(algo.tau))
        actor_params = _trainable(self.loss.actor_network_params)
        critic_params = _trainable(self.loss.qvalue_network_params)
        self.actor_opt = torch.optim.Adam(actor_params, lr=float(algo.actor_lr), weight_decay=float(algo.weight_decay))
        self.critic_opt = torch.optim.Adam(critic_params, lr=float(algo.critic_lr), weight_decay=float(algo.weight_decay))
        self.policy_delay = int(algo.td3.policy_delay)
        if self.policy_delay < 1:
            raise ValueError(f"algo.td3.policy_delay must be >= 1, got {self.policy_delay}")
        self.updates = 0

    exploration_step = DDPGAlgorithm.exploration_step
    exploration_scale = DDPGAlgorithm.exploration_scale

    def update(self, progress: float) -> dict[str, float]:
        """One critic step; every ``policy_delay``-th call also an actor step and the target update."""
        per = self.cfg.algo.per
        anneal_beta(self.buffer, per.beta, per.beta_end, progress)
        batch = self.buffer.sample()
        out = self.loss(batch)
        self.updates += 1
        actor_turn = self.updates % self.policy_delay == 0
        self.actor_opt.zero_grad(set_to_none=True)
        self.critic_opt.zero_grad(set_to_none=True)
        # The actor loss reaches the critics only through a detached copy: the sum is two backward passes.
        (out["loss_qvalue"] + (out["loss_actor"] if actor_turn else 0.0)).backward()
        max_norm = self.cfg.algo.max_grad_norm
        if max_norm is not None:
            nn.utils.clip_grad_norm_(_params_of(self.critic_opt), float(max_norm))
            nn.utils.clip_grad_norm_(_params_of(self.actor_opt), float(max_norm))
        self.critic_opt.step()
        if actor_turn:
            self.actor_opt.step()
            self.target_updater.step()
        td_abs = batch.get(self.loss.tensor_keys.priority).detach().sqrt()
        batch.set(PRIORITY_KEY, td_abs)
        self.buffer.update_tensordict_priority(batch)
        return {
            "loss_actor": float(out["loss_actor"].detach()),
            "loss_value": float(out["loss_qvalue"].detach()),
            "td_abs_error": float(td_abs.mean()),
            "q_value": float(out["pred_value"].mean()),
        }

    # Same state as the DDPG family (actor, loss with both critics and targets, optimizers, noise,
    # update count, optional buffer).
    state_dict = DDPGAlgorithm.state_dict
    load_state_dict = DDPGAlgorithm.load_state_dict
    eval_actor_from_state = DDPGAlgorithm.eval_actor_from_state
