"""Tests of the artificial potential field baseline (``PotentialFieldPolicy``)."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from usv_torchrl.controllers.potential_field import PotentialFieldPolicy
from usv_torchrl.envs import USVEnv
from usv_torchrl.envs.kinematics import integrate
from usv_torchrl.envs.usv_env import OBSERVATION_FIELDS, OBSTACLE_FIELDS, USVEnvConfig
from usv_torchrl.scenario import Scenario
from usv_torchrl.scenario.generator import random_scenarios
from usv_torchrl.scenario.schema import Circle

EMPTY = Scenario(size=(20, 20), start=(1, 1), goal=(19, 19), obstacles=(), name="empty")
ENV_KW = dict(direction="forward", min_speed=0.2, max_steps=150)


def _rollout(scenarios, k: int, **kw):
    scenarios = scenarios if isinstance(scenarios, list) else [scenarios]
    env = USVEnv(scenarios, batch_size=[len(scenarios)], k_nearest=k, **{**ENV_KW, **kw})
    policy = PotentialFieldPolicy.from_env(env)
    with torch.no_grad():
        td = env.rollout(env.config.max_steps, policy, break_when_any_done=False, break_when_all_done=True)
    return env, td


def _outcome(td):
    """Per boat: (success, collision, index of the first done step)."""
    nxt = td.get("next")
    done = nxt.get("done")[..., 0]
    t = done.shape[1]
    first = torch.where(done, torch.arange(t), t).amin(-1).clamp(max=t - 1)
    rows = torch.arange(done.shape[0])
    return nxt.get("success")[rows, first, 0], nxt.get("collision")[rows, first, 0], first


def _obs(k: int = 0, speed=0.5, omega=0.0, goal=(10.0, 0.0), slots=(), scale: float = 10.0):
    """A hand-made observation: edges 50 m away on every side, ``slots`` as (x, y, valid)."""
    gx, gy = goal
    dist = math.hypot(gx, gy)
    own = [speed, omega, gx / scale, gy / scale, dist / scale, gx / dist, gy / dist]
    own += [v / scale for v in (-50.0, 0.0, 50.0, 0.0, 0.0, -50.0, 0.0, 50.0)]
    block = []
    for x, y, valid in slots:
        block += [x / scale, y / scale, math.hypot(x, y) / scale, float(valid)]
    block += [0.0, 0.0, 30.0 / scale, 0.0] * (k - len(slots))
    return torch.tensor([own + block])


# --------------------------------------------------------------------------- hand-checked values


def test_layout_matches_env():
    assert len(OBSERVATION_FIELDS) == 15 and len(OBSTACLE_FIELDS) == 4
    for k in (0, 3, 8):
        assert PotentialFieldPolicy(k).observation_dim == USVEnv(EMPTY, k_nearest=k).observation_dim


def test_goal_dead_ahead_steers_straight_and_accelerates():
    a = PotentialFieldPolicy(0).actions(_obs(goal=(10.0, 0.0), speed=0.5))[0]
    assert a[0].item() == pytest.approx(0.0, abs=1e-6)
    # target speed max_speed (nothing ahead, no heading error): (1 - 0.5) / max_acceleration
    assert a[1].item() == pytest.approx(0.5 / 0.8, rel=1e-5)


def test_steering_sign_follows_kinematics():
    # Positive steering turns counter-clockwise (heading grows), i.e. to port = body +y.
    lim = USVEnvConfig().kinematics
    _, heading, *_ = integrate(lim, torch.tensor([[0.5, 0.0]]), torch.zeros(1, 2), torch.zeros(1), torch.ones(1),
                               torch.zeros(1))
    assert heading.item() > 0
    policy = PotentialFieldPolicy(0, limits=lim)
    port = policy.actions(_obs(goal=(10.0, 1.0)))[0, 0].item()
    starboard = policy.actions(_obs(goal=(10.0, -1.0)))[0, 0].item()
    # PD proportional term by hand: heading_gain * atan(0.1) / dt / (max_angular_acceleration * dt)
    expected = policy.heading_gain * math.atan(0.1) / lim.max_angular_acceleration
    assert port == pytest.approx(expected, rel=1e-4)
    assert starboard == pytest.approx(-expected, rel=1e-4)
    assert policy.actions(_obs(goal=(0.0, 10.0)))[0, 0].item() == 1.0  # hard to port, clamped


def test_damping_opposes_the_turn_rate():
    policy = PotentialFieldPolicy(0)
    steer = policy.actions(_obs(goal=(10.0, 0.0), omega=0.5))[0, 0].item()
    lim = policy.limits
    expected = -policy.damping_gain * 0.5 * lim.max_angular_velocity / lim.max_angular_acceleration
    assert steer == pytest.approx(expected, rel=1e-4)


def test_obstacle_ahead_pushes_away_and_slows_down():
    policy = PotentialFieldPolicy(2)
    free = policy.actions(_obs(k=2, goal=(10.0, 0.0)))[0]
    # Obstacle 0.8 m ahead, a little to port: steer to starboard, slow down.
    blocked = policy.actions(_obs(k=2, goal=(10.0, 0.0), slots=[(0.8, 0.1, 1)]))[0]
    assert blocked[0].item() < -0.5
    assert blocked[1].item() < free[1].item()
    # The same slot flagged invalid (absent) is ignored.
    ignored = policy.actions(_obs(k=2, goal=(10.0, 0.0), slots=[(0.8, 0.1, 0)]))[0]
    torch.testing.assert_close(ignored, free)


@pytest.mark.parametrize("batch", [(), (3,), (2, 3)])
@pytest.mark.parametrize("k", [0, 5])
def test_output_shape_and_bounds(batch, k):
    policy = PotentialFieldPolicy(k)
    obs = torch.randn(*batch, policy.observation_dim) * 3
    td = policy(TensorDict({"observation": obs}, batch_size=batch))
    action = td.get("action")
    assert action.shape == (*batch, 2)
    assert torch.isfinite(action).all() and action.abs().max() <= 1.0


def test_rejects_wrong_observation_size():
    with pytest.raises(ValueError, match="features"):
        PotentialFieldPolicy(3).actions(torch.zeros(2, 15 + 4 * 2))
    with pytest.raises(ValueError):
        PotentialFieldPolicy(-1)


def test_from_env_reads_layout_and_limits():
    env = USVEnv(EMPTY, k_nearest=3, obs_scale=5.0, max_angular_velocity_deg=15.0)
    policy = PotentialFieldPolicy.from_env(env, repulsive_gain=2.0)
    assert (policy.k, policy.obs_scale, policy.limits, policy.repulsive_gain) == (3, 5.0, env.limits, 2.0)
    assert policy.in_keys == ["observation"] and policy.out_keys == ["action"]


# --------------------------------------------------------------------------- closed loop


@pytest.mark.parametrize("k", [0, 5])
def test_reaches_goal_on_empty_map(k):
    _, td = _rollout(EMPTY, k)
    success, collision, first = _outcome(td)
    assert bool(success[0]) and not bool(collision[0])
    assert int(first[0]) < 40  # 25.5 m straight line at up to 1 m/step


def test_turns_round_without_oscillating():
    # Start pointing 90 deg off the goal (world -45 deg): a PD turn, not a limit cycle.
    _, td = _rollout(EMPTY, 0, initial_heading=-45.0, obs_scale=5.0)
    success, _, first = _outcome(td)
    assert bool(success[0])
    dpsi = td.get(("next", "heading_change"))[0, : int(first[0]) + 1, 0]
    turning = dpsi[dpsi.abs() > 1e-3]
    assert (turning[1:].sign() != turning[:-1].sign()).sum() <= 2


@pytest.mark.parametrize("offset", [0.0, 0.3, -0.3])
def test_goes_around_a_circle_on_the_straight_line(offset):
    circle = Circle(center=(10.0 + offset, 10.0 - offset), radius=1.5)
    scenario = Scenario(size=(20, 20), start=(1, 1), goal=(19, 19), obstacles=(circle,), name="circle")
    _, td = _rollout(scenario, 5)
    success, collision, first = _outcome(td)
    assert bool(success[0]) and not bool(collision[0])
    clearance = td.get(("next", "min_clearance"))[0, : int(first[0]) + 1, 0]
    assert clearance.min() > 0.1


def test_respects_kinematic_limits_on_random_maps():
    maps = random_scenarios(4, seed=3, size=(20, 20), n_obstacles=(20, 40))
    env, td = _rollout(maps, 8)
    lim = env.limits
    action = td.get("action")
    assert action.shape == (len(maps), td.shape[1], 2)
    assert action.abs().max() <= 1.0
    assert td.get(("next", "heading_change")).abs().max() <= lim.max_heading_change + 1e-6
    speed = td.get(("next", "speed"))
    assert speed.min() >= lim.min_speed - 1e-6 and speed.max() <= lim.max_speed + 1e-6


def test_works_with_k_zero_on_a_cluttered_map():
    maps = random_scenarios(2, seed=5, size=(20, 20), n_obstacles=(20, 40))
    env, td = _rollout(maps, 0)
    assert env.k == 0 and td.get("action").shape[-1] == 2
    assert torch.isfinite(td.get("action")).all()
