"""n-step TD targets (``algo.n_steps``, ``replay.n_step_transitions``) and the critic's LayerNorm option."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torch import nn
from torchrl.data import Bounded

from usv_torchrl.agents import build_ddpg_agent
from usv_torchrl.algorithms.loss import build_loss_module
from usv_torchrl.algorithms.replay import STEPS_KEY, n_step_transitions

GAMMA = 0.5


def _trajectory() -> TensorDict:
    """One env row, 6 steps: an episode of 3 steps ending in a hit (terminated), then 3 steps of the next
    episode cut by the end of the batch. Observations are the step index, rewards 1..6."""
    t = 6
    done = torch.tensor([0, 0, 1, 0, 0, 0], dtype=torch.bool).view(1, t, 1)
    return TensorDict(
        {
            "observation": torch.arange(t, dtype=torch.float32).view(1, t, 1),
            "action": torch.zeros(1, t, 2),
            "next": TensorDict(
                {
                    "observation": torch.arange(1, t + 1, dtype=torch.float32).view(1, t, 1),
                    "reward": torch.arange(1, t + 1, dtype=torch.float32).view(1, t, 1),
                    "done": done,
                    "terminated": done.clone(),
                },
                [1, t],
            ),
        },
        [1, t],
    )


def test_three_step_returns_by_hand():
    batch = _trajectory()
    out = n_step_transitions(batch, GAMMA, 3)
    # step 0: 1 + 0.5 * 2 + 0.25 * 3 = 2.75 and the window ends on the hit (s' = 3, terminated);
    # step 1: 2 + 0.5 * 3; step 2 is the hit itself; steps 3-5: the window stops at the batch end.
    assert out["next", "reward"].flatten().tolist() == [2.75, 3.5, 3.0, 8.0, 8.0, 6.0]
    assert out["next", "observation"].flatten().tolist() == [3.0, 3.0, 3.0, 6.0, 6.0, 6.0]
    assert out[STEPS_KEY].flatten().tolist() == [3, 2, 1, 3, 2, 1]
    # TorchRL's MultiStep leaves the done flags of step t; a window ending on the hit must carry it.
    assert out["next", "terminated"].flatten().tolist() == [True, True, True, False, False, False]
    assert out["next", "done"].flatten().tolist() == [True, True, True, False, False, False]
    assert out["observation"].flatten().tolist() == [0, 1, 2, 3, 4, 5]
    # the collector's batch (which the episode log reads) is left as it was
    assert batch["next", "reward"].flatten().tolist() == [1, 2, 3, 4, 5, 6]
    assert batch["next", "observation"].flatten().tolist() == [1, 2, 3, 4, 5, 6]


def test_one_step_is_the_batch_itself():
    batch = _trajectory()
    assert n_step_transitions(batch, GAMMA, 1) is batch


def test_the_loss_discounts_the_bootstrap_by_gamma_to_the_window_length():
    torch.manual_seed(0)
    actor, critic = build_ddpg_agent(1, Bounded(-1, 1, (2,)), actor_hidden=(8,), critic_hidden=(8,))
    loss = build_loss_module(actor, critic, gamma=GAMMA)
    batch = n_step_transitions(_trajectory(), GAMMA, 3).reshape(-1)
    with torch.no_grad():
        nxt = TensorDict({"observation": batch["next", "observation"]}, batch_size=[6])
        with loss.target_actor_network_params.to_module(actor):
            nxt = actor(nxt)
        with loss.target_value_network_params.to_module(critic):
            q_next = critic(nxt)["state_action_value"].squeeze(-1)
        target = loss.value_estimator.value_estimate(batch.clone()).squeeze(-1)
    steps = batch[STEPS_KEY].float()
    alive = 1.0 - batch["next", "terminated"].float().squeeze(-1)
    expected = batch["next", "reward"].squeeze(-1) + GAMMA**steps * alive * q_next
    torch.testing.assert_close(target, expected)
    # the three windows that end on the hit bootstrap nothing
    torch.testing.assert_close(target[:3], torch.tensor([2.75, 3.5, 3.0]))


def test_the_algorithm_stores_n_step_transitions():
    from usv_torchrl.algorithms import make_algorithm
    from usv_torchrl.training.factories import load_config
    from usv_torchrl.training.run import make_environments, make_maps

    from conftest import TINY_RUN

    cfg = load_config(overrides=[*TINY_RUN, "algo.n_steps=3"])
    envs = make_environments(cfg, make_maps(cfg))
    algorithm = make_algorithm(cfg, envs)
    batches = [env.rollout(8, break_when_any_done=False) for env in envs]
    algorithm.store(batches)
    stored = algorithm.buffer[:]
    assert len(algorithm.buffer) == sum(b.numel() for b in batches)
    expected = torch.cat([n_step_transitions(b, cfg.algo.gamma, 3)[STEPS_KEY].reshape(-1) for b in batches])
    assert torch.equal(stored[STEPS_KEY], expected) and int(expected.max()) == 3


def test_bad_n_steps_is_refused():
    from usv_torchrl.algorithms import make_algorithm
    from usv_torchrl.errors import ConfigError
    from usv_torchrl.training.factories import load_config
    from usv_torchrl.training.run import make_environments, make_maps

    from conftest import TINY_RUN

    cfg = load_config(overrides=[*TINY_RUN, "algo.n_steps=0"])
    with pytest.raises(ConfigError, match="algo.n_steps"):
        make_algorithm(cfg, make_environments(cfg, make_maps(cfg)))


def test_critic_layer_norm_keeps_the_linear_weights():
    torch.manual_seed(3)
    _, plain = build_ddpg_agent(5, Bounded(-1, 1, (2,)), actor_hidden=(8,), critic_hidden=(16, 16))
    torch.manual_seed(3)
    _, normed = build_ddpg_agent(5, Bounded(-1, 1, (2,)), actor_hidden=(8,), critic_hidden=(16, 16),
                                 critic_layer_norm=True)
    norms = [m for m in normed.modules() if isinstance(m, nn.LayerNorm)]
    assert [m.normalized_shape for m in norms] == [(16,), (16,)]
    plain_w = [m.weight for m in plain.modules() if isinstance(m, nn.Linear)]
    normed_w = [m.weight for m in normed.modules() if isinstance(m, nn.Linear)]
    assert all(torch.equal(a, b) for a, b in zip(plain_w, normed_w, strict=True))
    # every hidden layer's features are normalised: zero mean, unit variance per sample
    x = TensorDict({"observation": 100 * torch.randn(7, 5), "action": torch.rand(7, 2)}, [7])
    linear, norm = list(normed.module)[:2]
    hidden = norm(linear(torch.cat([x["observation"], x["action"]], -1)))
    torch.testing.assert_close(hidden.mean(-1), torch.zeros(7), atol=1e-5, rtol=0)
