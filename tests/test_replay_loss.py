"""Prioritized replay (usv_torchrl.algorithms.replay) and the DDPG update (usv_torchrl.algorithms.loss)."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.objectives import DDPGLoss

from usv_torchrl.agents import build_ddpg_agent
from usv_torchrl.algorithms.loss import (
    BoundDDPGLoss,
    build_loss_module,
    build_optimizers,
    build_target_updater,
    update_step,
)
from usv_torchrl.algorithms.replay import PRIORITY_KEY, anneal_beta, build_replay_buffer

OBS_DIM = 4
GAMMA = 0.9
TAU = 0.05
SPEC = Bounded(-1, 1, (2,))


def _data(n: int, seed: int = 0) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    terminated = torch.rand(n, 1, generator=g) < 0.3
    return TensorDict(
        {
            "observation": torch.randn(n, OBS_DIM, generator=g),
            "action": torch.rand(n, 2, generator=g) * 2 - 1,
            ("next", "observation"): torch.randn(n, OBS_DIM, generator=g),
            ("next", "reward"): torch.randn(n, 1, generator=g),
            ("next", "done"): terminated.clone(),
            ("next", "terminated"): terminated,
        },
        batch_size=[n],
    )


def _setup(seed: int = 0):
    torch.manual_seed(seed)
    actor, critic = build_ddpg_agent(OBS_DIM, SPEC, actor_hidden=(16,), critic_hidden=(16,))
    loss = build_loss_module(actor, critic, gamma=GAMMA)
    updater = build_target_updater(loss, tau=TAU)
    actor_opt, critic_opt = build_optimizers(loss, actor_lr=1e-3, critic_lr=1e-3)
    return actor, critic, loss, updater, actor_opt, critic_opt


def _tree(buffer, index) -> torch.Tensor:
    # PrioritizedSampler keeps (p + eps) ** alpha in a C++ sum tree indexed like the storage.
    return torch.as_tensor(buffer.sampler._sum_tree[torch.as_tensor(index)])


# ------------------------------------------------------------------- replay


def test_sample_has_index_and_weights():
    rb = build_replay_buffer(100, 16, alpha=0.6, beta=0.4, eps=1e-6)
    rb.extend(_data(40))
    sample = rb.sample()
    assert sample.batch_size == (16,)
    assert sample["index"].shape == (16,) and sample["priority_weight"].shape == (16,)
    assert rb.priority_key == PRIORITY_KEY == "td_abs_error"


def test_alpha_zero_is_uniform():
    rb = build_replay_buffer(100, 1000, alpha=0.0, beta=1.0, eps=1e-6)
    rb.extend(_data(50))
    g = torch.Generator().manual_seed(1)
    rb.update_priority(torch.arange(0, 50, 3), torch.rand(17, generator=g) * 100)
    rb.update_priority(torch.tensor([1, 2]), torch.tensor([1e-9, 1e6]))
    # every sampling probability (p + eps)^0 / sum is equal ...
    torch.testing.assert_close(_tree(rb, torch.arange(50)), torch.ones(50))
    # ... and every importance weight is 1
    for _ in range(5):
        assert torch.all(rb.sample()["priority_weight"] == 1.0)
    # sampled counts look uniform too (expected 400 each)
    counts = torch.bincount(torch.cat([rb.sample()["index"] for _ in range(20)]), minlength=50)
    assert counts.min() > 280 and counts.max() < 520


def test_importance_weights_and_beta_annealing():
    rb = build_replay_buffer(10, 64, alpha=1.0, beta=0.4, eps=0.0)
    rb.extend(_data(4))
    priorities = torch.tensor([1.0, 2.0, 4.0, 8.0])
    rb.update_priority(torch.arange(4), priorities)

    assert anneal_beta(rb, 0.4, 1.0, 0.0) == pytest.approx(0.4) and rb.sampler.beta == pytest.approx(0.4)
    assert anneal_beta(rb, 0.4, 1.0, 0.5) == pytest.approx(0.7) and rb.sampler.beta == pytest.approx(0.7)
    assert anneal_beta(rb, 0.4, 1.0, 1.0) == pytest.approx(1.0)
    assert anneal_beta(rb, 0.4, 1.0, 3.0) == pytest.approx(1.0)  # clamped
    assert anneal_beta(rb, 0.4, 1.0, -1.0) == pytest.approx(0.4)

    for beta in (0.0, 0.7, 1.0):
        anneal_beta(rb, 0.0, 1.0, beta)
        s = rb.sample()
        # w_i = (p_i / p_min) ** -beta
        expected = (priorities[s["index"]] / priorities.min()) ** -beta
        torch.testing.assert_close(s["priority_weight"], expected)


def test_new_items_get_the_max_priority():
    rb = build_replay_buffer(100, 8, alpha=1.0, beta=0.4, eps=0.0)
    rb.extend(_data(4))
    rb.update_priority(torch.arange(4), torch.tensor([0.5, 3.0, 0.1, 0.2]))
    rb.extend(_data(2, seed=1))
    torch.testing.assert_close(_tree(rb, torch.tensor([4, 5])), torch.tensor([3.0, 3.0]))


# --------------------------------------------------------------------- loss


def test_optimizers_hold_disjoint_actor_and_critic_params():
    actor, critic, loss, _, actor_opt, critic_opt = _setup()
    a = {id(p) for g in actor_opt.param_groups for p in g["params"]}
    c = {id(p) for g in critic_opt.param_groups for p in g["params"]}
    assert a == {id(p) for p in actor.parameters()}
    assert c == {id(p) for p in critic.parameters()}
    assert not a & c


def test_actor_and_critic_losses_do_not_cross():
    actor, critic, loss, *_ = _setup()
    batch = _data(32)
    out = loss(batch)
    out["loss_value"].backward(retain_graph=True)
    assert all(p.grad is None for p in actor.parameters())
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in critic.parameters())
    critic.zero_grad(set_to_none=True)
    out["loss_actor"].backward()
    assert all(p.grad is None for p in critic.parameters())
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in actor.parameters())


def test_td_abs_error_matches_hand_computed_target():
    actor, critic, loss, updater, actor_opt, critic_opt = _setup()
    # make the targets differ from the online networks so the check sees which ones are used
    with torch.no_grad():
        for p in loss.target_actor_network_params.values(True, True):
            if p.is_floating_point():
                p.add_(0.3 * torch.randn_like(p))
        for p in loss.target_value_network_params.values(True, True):
            p.add_(0.3 * torch.randn_like(p))
    batch = _data(64)
    with torch.no_grad():
        q = critic(batch.select("observation", "action").clone())["state_action_value"]
        nxt = TensorDict({"observation": batch["next", "observation"]}, batch_size=[64])
        with loss.target_actor_network_params.to_module(actor):
            nxt = actor(nxt)
        with loss.target_value_network_params.to_module(critic):
            q_next = critic(nxt)["state_action_value"]
        not_term = 1.0 - batch["next", "terminated"].float()
        y = batch["next", "reward"] + GAMMA * not_term * q_next
        delta = (q - y).abs().squeeze(-1)

    metrics = update_step(loss, actor_opt, critic_opt, updater, batch)
    torch.testing.assert_close(batch[PRIORITY_KEY], delta, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(batch["td_error"], delta**2, rtol=1e-5, atol=1e-6)  # DDPGLoss's own: squared
    assert metrics["td_abs_error"] == pytest.approx(delta.mean().item(), rel=1e-5)
    assert metrics["q_value"] == pytest.approx(q.mean().item(), rel=1e-5, abs=1e-6)
    assert metrics["loss_value"] == pytest.approx((delta**2).mean().item(), rel=1e-5)  # l2 = mse, no 1/2


def test_priorities_written_back_are_abs_td_error_plus_eps_to_the_alpha():
    alpha, eps = 0.6, 1e-3
    _, _, loss, updater, actor_opt, critic_opt = _setup()
    rb = build_replay_buffer(200, 32, alpha=alpha, beta=0.5, eps=eps)
    rb.extend(_data(100))
    batch = rb.sample()
    idx = batch["index"]
    before = _tree(rb, idx)
    torch.testing.assert_close(before, torch.full_like(before, (1.0 + eps) ** alpha))  # default priority 1
    update_step(loss, actor_opt, critic_opt, updater, batch, buffer=rb)
    after = _tree(rb, idx)
    expected = (batch[PRIORITY_KEY] + eps) ** alpha
    torch.testing.assert_close(after, expected)
    assert not torch.allclose(after, before)
    # untouched entries keep the default priority
    untouched = torch.tensor(sorted(set(range(100)) - set(idx.tolist())))
    torch.testing.assert_close(_tree(rb, untouched), torch.full((len(untouched),), (1.0 + eps) ** alpha))


def test_zero_priority_weight_sample_gives_no_critic_gradient():
    actor, critic, loss, *_ = _setup()
    two = _data(2, seed=3)

    def critic_grads(batch):
        critic.zero_grad(set_to_none=True)
        actor.zero_grad(set_to_none=True)
        out = loss(batch)
        out["loss_value"].backward()
        return [p.grad.clone() for p in critic.parameters()], out

    g_masked, out_masked = critic_grads(two.clone().set("priority_weight", torch.tensor([1.0, 0.0])))
    g_single, out_single = critic_grads(two[:1].clone().set("priority_weight", torch.tensor([1.0])))
    for a, b in zip(g_masked, g_single):
        torch.testing.assert_close(a, b)
    torch.testing.assert_close(out_masked["loss_value"], out_single["loss_value"])
    # TorchRL weights the actor loss with priority_weight as well
    torch.testing.assert_close(out_masked["loss_actor"], out_single["loss_actor"])

    # general case: weighted mean sum(w * l) / sum(w)
    w = torch.tensor([0.25, 0.5])
    l_each = [loss(two[i : i + 1].clone())["loss_value"] for i in range(2)]
    weighted = loss(two.clone().set("priority_weight", w))["loss_value"]
    torch.testing.assert_close(weighted, (w[0] * l_each[0] + w[1] * l_each[1]) / w.sum())


def test_target_networks_move_by_tau():
    actor, critic, loss, updater, actor_opt, critic_opt = _setup()
    key_a = ("module", "0", "module", "0", "weight")
    key_c = ("module", "0", "weight")
    # the targets start equal to the online networks
    torch.testing.assert_close(loss.target_actor_network_params[key_a], loss.actor_network_params[key_a])
    for _ in range(2):  # the second step starts from targets != online
        ta_old = loss.target_actor_network_params[key_a].clone()
        tc_old = loss.target_value_network_params[key_c].clone()
        a_old = loss.actor_network_params[key_a].detach().clone()
        update_step(loss, actor_opt, critic_opt, updater, _data(32))
        a_new = loss.actor_network_params[key_a].detach()
        c_new = loss.value_network_params[key_c].detach()
        assert not torch.allclose(a_new, a_old)  # the online actor was trained
        torch.testing.assert_close(loss.target_actor_network_params[key_a], (1 - TAU) * ta_old + TAU * a_new)
        torch.testing.assert_close(loss.target_value_network_params[key_c], (1 - TAU) * tc_old + TAU * c_new)
    # the loss trains the very modules the exploration policy uses
    assert loss.actor_network_params[key_a] is actor.module[0].module[0].weight


def test_update_step_metrics_and_grad_clipping():
    _, _, loss, updater, actor_opt, critic_opt = _setup()
    rb = build_replay_buffer(100, 16, alpha=0.6, beta=0.4, eps=1e-6)
    rb.extend(_data(50))
    m = update_step(loss, actor_opt, critic_opt, updater, rb.sample(), buffer=rb, max_grad_norm=1e-3)
    assert set(m) == {"loss_actor", "loss_value", "td_abs_error", "q_value",
                      "grad_norm_actor", "grad_norm_critic"}
    assert all(isinstance(v, float) and v == v for v in m.values())
    m = update_step(loss, actor_opt, critic_opt, updater, rb.sample())
    assert set(m) == {"loss_actor", "loss_value", "td_abs_error", "q_value"}


def test_bad_arguments():
    actor, critic = build_ddpg_agent(OBS_DIM, SPEC, actor_hidden=(8,), critic_hidden=(8,))
    with pytest.raises(ValueError, match="algo.gamma"):
        build_loss_module(actor, critic, gamma=1.5)
    with pytest.raises(ValueError, match="algo.loss_function"):
        build_loss_module(actor, critic, gamma=0.9, loss_function="huber")
    loss = build_loss_module(actor, critic, gamma=0.9)
    with pytest.raises(ValueError, match="algo.tau"):
        build_target_updater(loss, tau=0.0)


def test_a_buffer_without_a_default_batch_size_samples_what_it_is_asked():
    rb = build_replay_buffer(100, None, alpha=0.6, beta=0.4, eps=1e-6)
    rb.extend(_data(20))
    assert rb.sample(7).shape == (7,)
    with pytest.raises(ValueError, match="size and batch_size"):
        build_replay_buffer(100, 0, alpha=0.6, beta=0.4, eps=1e-6)


# ------------------------------------------------------------------- the cfg-taking factories
def test_the_factories_docstring_example_runs():
    # The module docstring of training/factories.py is the usage example of the make_* layer.
    import doctest

    import usv_torchrl.training.factories as factories

    result = doctest.testmod(factories, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 10 and result.failed == 0


# ------------------------------------------------------------------- the bound loss


def _losses_and_grads(loss, actor, critic, batch):
    for p in (*actor.parameters(), *critic.parameters()):
        p.grad = None
    batch = batch.clone()
    out = loss(batch)
    (out["loss_actor"] + out["loss_value"]).backward()
    grads = [p.grad.clone() for p in (*actor.parameters(), *critic.parameters())]
    return out.detach(), batch.get("td_error"), grads


def _assert_same_call(bound, stock, actor, critic, batch):
    out_b, td_b, g_b = _losses_and_grads(bound, actor, critic, batch)
    out_s, td_s, g_s = _losses_and_grads(stock, actor, critic, batch)
    assert sorted(out_b.keys()) == sorted(out_s.keys())
    for key in out_s.keys():
        assert torch.equal(out_b[key], out_s[key]), key
    assert torch.equal(td_b, td_s)
    assert len(g_b) == len(g_s) == len(list(actor.parameters())) + len(list(critic.parameters()))
    for a, b in zip(g_b, g_s):
        assert torch.equal(a, b)


def test_bound_loss_is_bitwise_torchrls_ddpg_loss_through_updates_and_loads():
    actor, critic, bound, updater, actor_opt, critic_opt = _setup()
    assert isinstance(bound, BoundDDPGLoss)
    stock = build_loss_module(actor, critic, gamma=GAMMA, bound=False)
    assert type(stock) is DDPGLoss
    assert list(bound.state_dict()) == list(stock.state_dict())  # checkpoints keep their keys
    data = _data(64, seed=3)
    data["priority_weight"] = torch.rand(64, generator=torch.Generator().manual_seed(4)) + 0.5
    for step in range(4):  # online weights move (Adam), targets move (soft update): the copies follow
        stock.load_state_dict(bound.state_dict())
        _assert_same_call(bound, stock, actor, critic, data[16 * step:16 * step + 16])
        update_step(bound, actor_opt, critic_opt, updater, data[16 * step:16 * step + 16])
    target_before = bound(data.clone())["target_value"]
    # a checkpoint load writes the target tensors in place: the bound target copy reads the new ones
    state = bound.state_dict()
    for key in state:
        if key.startswith("target_"):
            state[key] = state[key] + 0.25
    bound.load_state_dict(state)
    stock.load_state_dict(state)
    assert not torch.equal(bound(data.clone())["target_value"], target_before)
    _assert_same_call(bound, stock, actor, critic, data)


def test_bound_loss_puts_no_gradient_on_its_copies_and_rebinds_after_to():
    actor, critic, bound, *_ = _setup()
    data = _data(32)
    out = bound(data)
    (out["loss_actor"] + out["loss_value"]).backward()
    copies = (bound._detached_critic, bound._target_actor_critic)
    assert all(p.grad is None and not p.requires_grad for c in copies for p in c.parameters())
    assert all(p.grad is not None for p in critic.parameters())  # the value loss's gradient
    assert not any(n.startswith(("_detached", "_target_actor_critic")) for n, _ in bound.named_modules())
    old = bound._target_actor_critic
    bound.to(torch.float64).to(torch.float32)  # _apply replaces the tensors: the copies are rebuilt on them
    assert bound._target_actor_critic is not old
    target = dict(bound._target_actor_critic.named_parameters())
    for key, value in bound.target_value_network_params.flatten_keys(".").items():
        assert target[f"module.1.{key}"].data_ptr() == value.data_ptr()
