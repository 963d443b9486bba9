"""The gymnasium view ``USVGymEnv`` (``usv_torchrl/USV-v0``): checker, registration, equality with ``USVEnv``."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from tensordict import TensorDict

import usv_torchrl.envs  # noqa: F401  (registers usv_torchrl/USV-v0)
from usv_torchrl.envs import GYM_ID, REWARD_TERMS, USVEnv, USVGymEnv
from usv_torchrl.envs.gym_env import resolve_scenario

# The checker's remarks that do not apply: the observation is unbounded by design (offsets and
# clearances in metres / obs_scale), and there is nothing to render.
HARMLESS = ("observation space minimum value is -infinity", "observation space maximum value is infinity",
            "not having a spec", "render")


@pytest.mark.parametrize("options", [{}, {"k_nearest": None, "initial_heading": [-90, 90], "reward": "sparse"}])
def test_gymnasium_env_checker(options):
    env = USVGymEnv("paper_20x20", **options)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    other = [str(w.message) for w in caught if not any(h in str(w.message) for h in HARMLESS)]
    assert not other, other


def test_spaces_and_info():
    env = USVGymEnv("paper_20x20")
    assert env.observation_space.shape == (15 + 4 * 5,)
    assert env.observation_space.dtype == np.float32
    assert env.action_space.shape == (2,)
    obs, info = env.reset(seed=3)
    assert obs.dtype == np.float32 and obs in env.observation_space
    assert set(info) == {"success", "collision", "position", "min_clearance", "reward_terms"}
    assert set(info["reward_terms"]) == set(REWARD_TERMS)
    np.testing.assert_allclose(info["position"], [0.0, 0.0])
    obs, reward, terminated, truncated, info = env.step(np.array([0.0, 1.0], dtype=np.float32))
    assert isinstance(reward, float) and isinstance(terminated, bool) and isinstance(truncated, bool)
    assert reward == pytest.approx(sum(info["reward_terms"].values()), abs=1e-5)
    np.testing.assert_allclose(info["position"], [0.8 / np.sqrt(2)] * 2, atol=1e-6)


def test_gymnasium_make():
    env = gymnasium.make(GYM_ID, scenario="open_20x20")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (15 + 4 * 5,)
    assert env.spec.id == GYM_ID
    # Options pass through; a YAML path and a Scenario object work as well.
    env = gymnasium.make(GYM_ID, scenario=resolve_scenario("map_25x25_80"), k_nearest=3, max_steps=7)
    assert env.observation_space.shape == (15 + 4 * 3,)
    env.reset(seed=0)
    for _ in range(7):
        *_, terminated, truncated, _ = env.step(np.array([0.0, -1.0], dtype=np.float32))
    assert truncated and not terminated
    path = resolve_scenario.__globals__["PRESET_DIR"] / "paper_20x20.yaml"
    assert gymnasium.make(GYM_ID, scenario=str(path)).unwrapped.scenario == resolve_scenario("paper_20x20")


@pytest.mark.parametrize("scenario", ["paper_20x20", "map_25x25_80"])
def test_same_transitions_as_usv_env(scenario):
    options = dict(initial_heading=[-180, 180], max_steps=25)  # random starts (seeded), resets within 100 steps
    seed = 5
    actions = np.random.default_rng(0).uniform(-1, 1, size=(100, 2)).astype(np.float32)

    genv = gymnasium.make(GYM_ID, scenario=scenario, **options)
    g_obs, _ = genv.reset(seed=seed)

    tenv = USVEnv(resolve_scenario(scenario), batch_size=[1], **options)
    tenv.set_seed(seed)
    td = tenv.reset()
    t_obs = td["observation"][0].numpy()

    n_done = 0
    for a in actions:
        np.testing.assert_array_equal(g_obs, t_obs)
        g_obs, g_rew, g_term, g_trunc, _ = genv.step(a)
        nxt = tenv.step(TensorDict({"action": torch.from_numpy(a).reshape(1, 2)}, batch_size=[1]))["next"]
        t_obs = nxt["observation"][0].numpy()
        np.testing.assert_array_equal(g_obs, t_obs)
        assert g_rew == nxt["reward"].item()
        assert g_term == nxt["terminated"].item() and g_trunc == nxt["truncated"].item()
        if g_term or g_trunc:
            n_done += 1
            g_obs, _ = genv.reset()
            t_obs = tenv.reset()["observation"][0].numpy()
    assert n_done >= 3
