"""Actor/critic builders and exploration noise (usv_torchrl.agents)."""

from __future__ import annotations

import io

import pytest
import torch
from tensordict import TensorDict
from torch import nn
from torchrl.data import Bounded
from torchrl.envs.utils import ExplorationType, set_exploration_type

from usv_torchrl.agents import (
    ACTIVATIONS,
    ConstantGaussianNoise,
    InverseStepGaussianNoise,
    OUNoise,
    build_ddpg_agent,
    build_exploration_policy,
    get_noise_module,
)

OBS_DIM = 6
SPEC = Bounded(-1, 1, (2,))


def _obs(batch: int, scale: float = 1.0) -> TensorDict:
    return TensorDict({"observation": scale * torch.randn(batch, OBS_DIM)}, batch_size=[batch])


def _zero_actor():
    """An actor whose deterministic action is exactly 0 (tanh(0) mapped onto [-1, 1])."""
    actor, _ = build_ddpg_agent(OBS_DIM, SPEC, actor_hidden=(8,), critic_hidden=(8,))
    last = [m for m in actor.modules() if isinstance(m, nn.Linear)][-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
    return actor


# --------------------------------------------------------------------- networks


def test_actor_and_critic_shapes_and_bounds():
    torch.manual_seed(0)
    actor, critic = build_ddpg_agent(OBS_DIM, SPEC, actor_hidden=(32, 32), critic_hidden=(32, 32))
    td = actor(_obs(64, scale=100.0))  # huge inputs: tanh must still keep actions in bounds
    assert td["action"].shape == (64, 2)
    assert td["action"].abs().max() <= 1.0
    td = critic(td)
    assert td["state_action_value"].shape == (64, 1)


def test_batched_action_spec_is_accepted():
    # env.action_spec is batched (N, 2); the networks must still work for any batch size.
    actor, critic = build_ddpg_agent(OBS_DIM, Bounded(-1, 1, (5, 2)), actor_hidden=(8,), critic_hidden=(8,))
    td = critic(actor(_obs(3)))
    assert td["action"].shape == (3, 2)
    assert td["state_action_value"].shape == (3, 1)


def test_final_actor_layer_is_small():
    actor, _ = build_ddpg_agent(OBS_DIM, SPEC)
    last = [m for m in actor.modules() if isinstance(m, nn.Linear)][-1]
    assert last.weight.abs().max() <= 3e-3 and last.bias.abs().max() <= 3e-3
    # so the first actions are far from the tanh saturation
    assert actor(_obs(128))["action"].abs().max() < 0.2


@pytest.mark.parametrize("name", sorted(ACTIVATIONS))
def test_activations(name):
    actor, critic = build_ddpg_agent(OBS_DIM, SPEC, actor_hidden=(8,), critic_hidden=(8,), activation=name)
    assert any(isinstance(m, ACTIVATIONS[name]) for m in actor.modules())
    assert any(isinstance(m, ACTIVATIONS[name]) for m in critic.modules())


def test_bad_activation_names_the_field():
    with pytest.raises(ValueError, match=r"algo\.activation.*'swish'"):
        build_ddpg_agent(OBS_DIM, SPEC, activation="swish")


# -------------------------------------------------------------------- noise


def _empirical_variance(policy, n: int = 20_000) -> float:
    td = policy(_obs(n))
    return td["action"].var().item()


def test_inverse_step_variance_follows_one_over_step():
    torch.manual_seed(0)
    wide = Bounded(-100.0, 100.0, (2,))  # wide clipping bounds: clipping cannot bias the variance
    for decay in (1.0, 10.0):
        policy = build_exploration_policy(_zero_actor(), wide, "inverse_step", scale=1.0, floor=0.0,
                                          decay_steps=decay)
        noise = get_noise_module(policy)
        assert noise is policy[-1] and isinstance(noise, InverseStepGaussianNoise)
        t = 0
        for target_t in (0, 1, 9, 99, 999):
            noise.step(target_t - t)
            t = target_t
            expected = decay / (decay + t)
            assert noise.sigma.item() ** 2 == pytest.approx(expected, rel=1e-6)
            assert _empirical_variance(policy) == pytest.approx(expected, rel=0.05)
        assert int(noise.step_count) == 999


def test_inverse_step_scale_and_floor():
    torch.manual_seed(1)
    wide = Bounded(-100.0, 100.0, (2,))
    policy = build_exploration_policy(_zero_actor(), wide, "inverse_step", scale=2.0, floor=0.2,
                                      decay_steps=4.0)
    noise = policy[-1]
    assert noise.sigma.item() == pytest.approx(2.0)
    noise.step(4)  # variance 4 * 4 / 8 = 2
    assert noise.sigma.item() ** 2 == pytest.approx(2.0, rel=1e-6)
    noise.step(10**7)  # 4 * 4 / 1e7 << floor^2
    assert noise.sigma.item() == pytest.approx(0.2, rel=1e-6)
    assert _empirical_variance(policy) == pytest.approx(0.04, rel=0.05)
    noise.step(10**9)
    assert noise.sigma.item() == pytest.approx(0.2, rel=1e-6)


def test_noisy_actions_are_clipped_to_the_spec():
    torch.manual_seed(2)
    policy = build_exploration_policy(_zero_actor(), SPEC, "inverse_step", scale=10.0, floor=0.0,
                                      decay_steps=1.0)
    action = policy(_obs(2_000))["action"]
    assert action.abs().max() <= 1.0
    assert (action.abs() == 1.0).float().mean() > 0.5  # most samples hit the bounds


def test_no_noise_under_deterministic_exploration():
    torch.manual_seed(3)
    actor, _ = build_ddpg_agent(OBS_DIM, SPEC, actor_hidden=(8,), critic_hidden=(8,))
    td = _obs(256)
    clean = actor(td.clone())["action"]
    for schedule in ("inverse_step", "constant", "ou"):
        policy = build_exploration_policy(actor, SPEC, schedule, scale=0.5, floor=0.1, decay_steps=10.0)
        noisy_in = td.clone().set("is_init", torch.ones(256, 1, dtype=torch.bool))
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            torch.testing.assert_close(policy(noisy_in.clone())["action"], clean)
        with set_exploration_type(ExplorationType.RANDOM):
            assert not torch.allclose(policy(noisy_in.clone())["action"], clean)
        # the default (no mode set, as in the collector) explores
        assert not torch.allclose(policy(noisy_in.clone())["action"], clean)


def test_state_dict_round_trip_restores_sigma_and_step_count():
    actor, _ = build_ddpg_agent(OBS_DIM, SPEC, actor_hidden=(8,), critic_hidden=(8,))
    policy = build_exploration_policy(actor, SPEC, "inverse_step", scale=1.0, floor=0.01, decay_steps=50.0)
    policy[-1].step(123)
    buf = io.BytesIO()
    torch.save(policy.state_dict(), buf)
    buf.seek(0)
    assert "module.1.sigma" in policy.state_dict() and "module.1.step_count" in policy.state_dict()

    actor2, _ = build_ddpg_agent(OBS_DIM, SPEC, actor_hidden=(8,), critic_hidden=(8,))
    restored = build_exploration_policy(actor2, SPEC, "inverse_step", scale=1.0, floor=0.01, decay_steps=50.0)
    assert int(restored[-1].step_count) == 0
    restored.load_state_dict(torch.load(buf))
    assert int(restored[-1].step_count) == 123
    assert restored[-1].sigma.item() == pytest.approx(policy[-1].sigma.item())
    assert restored[-1].sigma.item() ** 2 == pytest.approx(50.0 / 173.0, rel=1e-6)
    # the schedule continues from the restored count
    policy[-1].step(7)
    restored[-1].step(7)
    assert restored[-1].sigma.item() == pytest.approx(policy[-1].sigma.item())


def test_constant_schedule():
    torch.manual_seed(4)
    policy = build_exploration_policy(_zero_actor(), SPEC, "constant", scale=0.3, floor=0.0, decay_steps=1.0)
    noise = policy[-1]
    assert isinstance(noise, ConstantGaussianNoise)
    noise.step(10_000)
    assert noise.sigma.item() == pytest.approx(0.3)
    action = policy(_obs(20_000))["action"]
    assert action.abs().max() <= 1.0
    assert action.var().item() == pytest.approx(0.09, rel=0.06)  # clipping at 3.3 sigma is negligible


def test_ou_schedule_builds_and_stays_in_bounds():
    torch.manual_seed(5)
    actor, _ = build_ddpg_agent(OBS_DIM, SPEC, actor_hidden=(8,), critic_hidden=(8,))
    policy = build_exploration_policy(actor, Bounded(-1, 1, (4, 2)), "ou", scale=1.0, floor=0.0,
                                      decay_steps=1.0, ou_theta=0.3, ou_sigma=0.5)
    noise = policy[-1]
    assert isinstance(noise, OUNoise)
    assert noise.ou.theta == 0.3 and noise.ou.sigma == 0.5
    td = _obs(16).set("is_init", torch.ones(16, 1, dtype=torch.bool))
    for _ in range(5):
        td = policy(td)
        assert td["action"].shape == (16, 2)
        assert td["action"].abs().max() <= 1.0
        td.set("is_init", torch.zeros(16, 1, dtype=torch.bool))
    noise.step(16)
    assert int(noise.step_count) == 16 and noise.eps.item() == pytest.approx(1.0)  # annealing disabled


def test_bad_schedule_name_names_the_field():
    actor, _ = build_ddpg_agent(OBS_DIM, SPEC, actor_hidden=(8,), critic_hidden=(8,))
    with pytest.raises(ValueError, match=r"algo\.noise\.schedule.*'linear'"):
        build_exploration_policy(actor, SPEC, "linear", scale=1.0, floor=0.0, decay_steps=1.0)


def test_bad_noise_parameters():
    actor, _ = build_ddpg_agent(OBS_DIM, SPEC, actor_hidden=(8,), critic_hidden=(8,))
    with pytest.raises(ValueError, match=r"algo\.noise\.decay_steps"):
        build_exploration_policy(actor, SPEC, "inverse_step", scale=1.0, floor=0.0, decay_steps=0.0)
    with pytest.raises(ValueError, match=r"algo\.noise\.scale"):
        build_exploration_policy(actor, SPEC, "constant", scale=-1.0, floor=0.0, decay_steps=1.0)
