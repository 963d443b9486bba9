"""The cost-of-an-update options of the DDPG family (issue 12): ``algo.optimizer_impl``,
``algo.compile``, and the default path they leave bitwise unchanged.

No timings here (``benchmarks/train_throughput.py --options`` measures them): the default update
must give bitwise the parameters of TorchRL's plain components (its loss module, for-loop Adam, its
``SoftUpdate``), the options finite losses close to the default, bad values a ``ConfigError``
naming the key, and checkpoints must round-trip with the options on.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.objectives import DDPGLoss, SoftUpdate

from usv_torchrl.agents import build_ddpg_agent
from usv_torchrl.algorithms import make_algorithm
from usv_torchrl.algorithms.ddpg import DDPGAlgoConfig
from usv_torchrl.algorithms.loss import (
    BoundDDPGLoss,
    ForeachSoftUpdate,
    build_loss_forward,
    build_loss_module,
    build_optimizers,
    build_target_updater,
    update_step,
)
from usv_torchrl.algorithms.replay import build_replay_buffer
from usv_torchrl.errors import ConfigError
from usv_torchrl.training.factories import load_config
from usv_torchrl.training.run import make_environments, make_maps

from conftest import TINY_RUN

FAMILIES = ("ddpg", "td3")


def _algorithm(family: str, *overrides: str):
    """A tiny DDPG-family learner whose buffer holds one random rollout of both collectors."""
    cfg = load_config(overrides=[*TINY_RUN, "logger=none", f"algo.family={family}", "seed=0", *overrides])
    torch.manual_seed(0)
    np.random.seed(0)
    envs = make_environments(cfg, make_maps(cfg))
    algo = make_algorithm(cfg, envs)
    for env in envs:
        env.set_seed(0)
    algo.store([env.rollout(16, break_when_any_done=False) for env in envs])
    return algo


def _state(algo) -> list[torch.Tensor]:
    """Every tensor of the loss module (online and target parameters, buffers), copied."""
    return [t.detach().clone() for t in (*algo.loss.parameters(), *algo.loss.buffers())]


def _updates(algo, n: int, seed: int = 1) -> list[dict[str, float]]:
    torch.manual_seed(seed)
    np.random.seed(seed)  # the prioritized sampler draws from numpy's global generator
    return [algo.update(0.5) for _ in range(n)]


def _as_torchrl_plain(algo) -> None:
    """The learner's update made of TorchRL's and torch's plain parts, as before issue 12: the loss
    module itself (for DDPG TorchRL's ``DDPGLoss``, not the bound one), default (for-loop on CPU)
    Adam and TorchRL's ``SoftUpdate``."""
    assert algo.loss_forward is algo.loss
    if algo.config.family == "ddpg":
        assert isinstance(algo.loss, BoundDDPGLoss)
        loss = build_loss_module(algo.actor, algo.critic, gamma=float(algo.config.gamma), bound=False)
        assert type(loss) is DDPGLoss
        loss.load_state_dict(algo.loss.state_dict())
        algo.loss = algo.loss_forward = loss
    for name in ("actor_opt", "critic_opt"):
        old = getattr(algo, name)
        group = old.param_groups[0]
        setattr(algo, name, torch.optim.Adam(group["params"], lr=group["lr"], weight_decay=group["weight_decay"]))
    algo.target_updater = SoftUpdate(algo.loss, tau=float(algo.config.tau))


def _assert_equal(a: list[torch.Tensor], b: list[torch.Tensor]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert torch.equal(x, y), (x - y).abs().max()


# ------------------------------------------------------------------------- the default path


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("extra", [(), ("algo.weight_decay=0.01", "algo.max_grad_norm=0.5")])
def test_the_default_update_is_bitwise_torchrls_plain_update(family, extra):
    reference = _algorithm(family, *extra)
    _as_torchrl_plain(reference)
    ref_metrics = _updates(reference, 6)  # TD3: 3 actor steps and target updates
    algo = _algorithm(family, *extra)
    assert isinstance(algo.target_updater, ForeachSoftUpdate)
    assert all(g["foreach"] for opt in (algo.actor_opt, algo.critic_opt) for g in opt.param_groups)
    metrics = _updates(algo, 6)
    assert metrics == ref_metrics
    _assert_equal(_state(algo), _state(reference))


@pytest.mark.parametrize("extra", [("algo.residual.enabled=true",),
                                   ("algo.residual.enabled=true", "algo.residual.penalty=0.1"),
                                   ("algo.residual.enabled=true", "algo.residual.cache_prior=true")])
def test_the_residual_actors_update_is_bitwise_torchrls_plain_update(extra):
    """The bound loss's copy of the actor-critic holds a copy of the residual actor's prior: that
    copy must compute what TorchRL's loss computes with the prior itself."""
    reference = _algorithm("ddpg", *extra)
    _as_torchrl_plain(reference)
    ref_metrics = _updates(reference, 4)
    algo = _algorithm("ddpg", *extra)
    assert _updates(algo, 4) == ref_metrics
    _assert_equal(_state(algo), _state(reference))


def _data(n: int, obs_dim: int = 6) -> TensorDict:
    g = torch.Generator().manual_seed(0)
    terminated = torch.rand(n, 1, generator=g) < 0.2
    return TensorDict({
        "observation": torch.randn(n, obs_dim, generator=g), "action": torch.rand(n, 2, generator=g) * 2 - 1,
        ("next", "observation"): torch.randn(n, obs_dim, generator=g),
        ("next", "reward"): torch.randn(n, 1, generator=g),
        ("next", "done"): terminated.clone(), ("next", "terminated"): terminated,
    }, batch_size=[n])


#: (loss_actor, loss_value) of the 5 updates below, printed by the code before issue 12 (HEAD 5a42f21's
#: ``loss.py``) on the 2-core Xeon VM; the tolerance leaves room for another CPU's rounding.
FROZEN = [(-0.1887787, 0.7358422), (-0.181992, 0.9831854), (-0.181982, 0.9221578), (-0.1855556, 0.6916734),
          (-0.1847114, 0.8642111)]


def test_update_step_reproduces_the_losses_printed_before_issue_12():
    torch.manual_seed(0)
    actor, critic = build_ddpg_agent(6, Bounded(-1, 1, (2,)), actor_hidden=(16, 16), critic_hidden=(16, 16))
    loss = build_loss_module(actor, critic, gamma=0.9)
    updater = build_target_updater(loss, tau=0.05)
    actor_opt, critic_opt = build_optimizers(loss, 1e-3, 1e-3)
    buffer = build_replay_buffer(200, 32, alpha=0.6, beta=0.4, eps=1e-6)
    buffer.extend(_data(128))
    np.random.seed(0)
    out = [update_step(loss, actor_opt, critic_opt, updater, buffer.sample(), buffer) for _ in range(5)]
    got = [v for m in out for v in (m["loss_actor"], m["loss_value"])]
    assert got == pytest.approx([v for pair in FROZEN for v in pair], rel=1e-4, abs=1e-6)


def test_foreach_soft_update_is_bitwise_torchrls():
    torch.manual_seed(0)
    actor, critic = build_ddpg_agent(6, Bounded(-1, 1, (2,)), actor_hidden=(16,), critic_hidden=(16,))
    losses = [build_loss_module(actor, critic, gamma=0.9) for _ in range(2)]
    updaters = [SoftUpdate(losses[0], tau=0.3), ForeachSoftUpdate(losses[1], tau=0.3)]
    for _ in range(4):
        with torch.no_grad():
            for p in actor.parameters():
                p.add_(torch.randn_like(p))
        for u in updaters:
            u.step()
    _assert_equal(list(losses[0].target_actor_network_params.values(True, True)),
                  list(losses[1].target_actor_network_params.values(True, True)))
    _assert_equal(list(losses[0].target_value_network_params.values(True, True)),
                  list(losses[1].target_value_network_params.values(True, True)))


# ------------------------------------------------------------------------------- the options


def _assert_close_to_default(family: str, *options: str, tol: float = 1e-5) -> None:
    reference = _algorithm(family)
    ref_metrics = _updates(reference, 5)
    algo = _algorithm(family, *options)
    metrics = _updates(algo, 5)
    for m, r in zip(metrics, ref_metrics):
        assert all(np.isfinite(v) for v in m.values())
        assert m["loss_value"] == pytest.approx(r["loss_value"], rel=1e-4, abs=tol)
        assert m["loss_actor"] == pytest.approx(r["loss_actor"], rel=1e-4, abs=tol)
    for x, y in zip(_state(algo), _state(reference)):
        assert (x - y).abs().max() <= tol


@pytest.mark.parametrize("family", FAMILIES)
def test_fused_adam_stays_close_to_the_default(family):
    algo = _algorithm(family, "algo.optimizer_impl=fused")
    assert all(g["fused"] for g in algo.critic_opt.param_groups)
    _assert_close_to_default(family, "algo.optimizer_impl=fused")


@pytest.mark.parametrize(("family", "options"), [
    ("ddpg", ("algo.compile=true", "algo.optimizer_impl=fused")),
    ("td3", ("algo.compile=true",)),  # TorchRL's TD3Loss (vmap) compiled; the same noise draws as eager
])
def test_compiled_update_stays_close_to_eager(family, options):
    _assert_close_to_default(family, *options)


# ------------------------------------------------------------------------------ bad values


@pytest.mark.parametrize(("override", "key"), [
    ("algo.optimizer_impl=sgd", "algo.optimizer_impl"),
])
@pytest.mark.parametrize("family", FAMILIES)
def test_bad_option_values_raise_a_config_error_naming_the_key(family, override, key):
    cfg = load_config(overrides=[*TINY_RUN, "logger=none", f"algo.family={family}", override])
    envs = make_environments(cfg, make_maps(cfg))
    with pytest.raises(ConfigError, match=key):
        make_algorithm(cfg, envs)


def test_compile_must_be_a_bool():
    torch.manual_seed(0)
    actor, critic = build_ddpg_agent(6, Bounded(-1, 1, (2,)), actor_hidden=(16,), critic_hidden=(16,))
    loss = build_loss_module(actor, critic, gamma=0.9)
    with pytest.raises(ConfigError, match="algo.compile"):
        build_loss_forward(loss, compile="yes")
    assert DDPGAlgoConfig().compile is False
    assert build_loss_forward(loss) is loss  # the default: TorchRL's loss module itself


# ------------------------------------------------------------------------------ checkpoints


def _saved(state: dict) -> dict:
    """``state`` written and read back, as a checkpoint file is (a state dict shares the tensors)."""
    buf = io.BytesIO()
    torch.save(state, buf)
    buf.seek(0)
    return torch.load(buf, weights_only=False)


@pytest.mark.parametrize(("family", "options"), [
    ("ddpg", ("algo.optimizer_impl=fused",)),
    ("td3", ("algo.optimizer_impl=fused",)),
    ("ddpg", ("algo.compile=true",)),
])
def test_checkpoint_round_trip_with_the_options_on(family, options):
    a = _algorithm(family, *options)
    _updates(a, 3)
    state = _saved(a.state_dict(with_buffer=True))
    continued = _updates(a, 3, seed=7)
    # A second learner that has already updated (its soft-update pairs, compiled code and optimizer
    # state exist), then loads the checkpoint: it must continue exactly as the first.
    b = _algorithm(family, *options)
    _updates(b, 2, seed=3)
    b.load_state_dict(state)
    assert b.updates == 3
    assert _updates(b, 3, seed=7) == continued
    _assert_equal(_state(b), _state(a))


def test_loading_a_checkpoint_keeps_the_runs_optimizer_impl():
    a = _algorithm("ddpg", "algo.optimizer_impl=for_loop")
    _updates(a, 2)
    b = _algorithm("ddpg", "algo.optimizer_impl=fused")
    b.load_state_dict(_saved(a.state_dict()))
    for opt in (b.actor_opt, b.critic_opt):
        assert all(g["fused"] and not g["foreach"] for g in opt.param_groups)
    assert all(np.isfinite(m["loss_value"]) for m in _updates(b, 2))
