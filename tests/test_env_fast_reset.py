"""``USVEnv.maybe_reset`` (done rows only) gives exactly what ``EnvBase.maybe_reset`` gives."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import EnvBase

from usv_torchrl.envs import USVEnv
from usv_torchrl.resources import conf_dir
from usv_torchrl.scenario import Scenario, Vessel

PAPER = Scenario.from_yaml(conf_dir() / "scenario" / "paper_20x20.yaml")
MAP80 = Scenario.from_yaml(conf_dir() / "scenario" / "map_25x25_80.yaml")
TRIANGLES = Scenario.from_yaml(conf_dir() / "scenario" / "paper_triangles.yaml")


def _traffic() -> Scenario:
    vessel = Vessel(start=(10.0, 2.0), heading_deg=90.0, speed=0.5, radius=0.5)
    return dataclasses.replace(PAPER, vessels=(vessel,))


CASES = {
    "shared": (PAPER, dict(direction="both")),
    "per_boat": ([PAPER, MAP80, TRIANGLES, PAPER, MAP80, TRIANGLES], dict(k_nearest=3)),
    "per_reset_route": ([PAPER, MAP80, TRIANGLES], dict(map_sampling="per_reset", guidance="route",
                                                        initial_heading=[-90.0, 90.0], k_nearest=4)),
    "traffic": (_traffic(), dict(k_vessels=1, direction="both")),
}


def _pair(case: str) -> tuple[USVEnv, USVEnv]:
    scenarios, options = CASES[case]
    envs = tuple(USVEnv(scenarios, batch_size=[6], **options) for _ in range(2))
    for env in envs:
        env.set_seed(5)
        env.reset()
    return envs


@pytest.mark.parametrize("case", sorted(CASES))
def test_maybe_reset_equals_envbase_maybe_reset(case):
    env, ref = _pair(case)
    actions = torch.rand(8, 6, 2, generator=torch.Generator().manual_seed(1)) * 2 - 1
    td = env.reset()
    for a in actions:
        td = env.step(td.set("action", a))
        td = env.step_mdp(td)
    done = torch.tensor([True, False, False, True, False, True]).unsqueeze(-1)
    td["done"] = done
    ref.set_sim_state(env.get_sim_state())
    before = td.clone()
    got = env.maybe_reset(td.clone())
    want = EnvBase.maybe_reset(ref, td.clone())
    assert set(got.keys(True, True)) == set(want.keys(True, True))
    for key in want.keys(True, True):
        assert torch.equal(got[key], want[key]), key
    for key, value in env.get_sim_state().items():
        if key != "_rng":
            assert torch.equal(value, ref.get_sim_state()[key]), key
    rows = done.squeeze(-1)
    # The done boats start over (zero steps, no action yet); the others keep every entry.
    assert got["step_count"][rows].tolist() == [[0]] * 3 and (got["action"][rows] == 0).all()
    for key in before.keys(True, True):
        assert torch.equal(got[key][~rows], before[key][~rows]), key
    # Copies, not in-place writes: the tensors of the input (the trajectory's) keep their values.
    assert torch.equal(td["observation"], before["observation"])


def test_maybe_reset_without_done_rows_returns_the_input_and_falls_back_without_a_done_key():
    env, _ = _pair("shared")
    td = env.reset()
    assert env.maybe_reset(td) is td
    partial = TensorDict({"_reset": torch.zeros(6, 1, dtype=torch.bool)}, batch_size=[6])
    assert env.maybe_reset(partial) is partial  # EnvBase's path: no done key, nothing to reset


def test_a_rollout_with_resets_matches_step_by_step_envbase_resets():
    env, ref = _pair("per_boat")
    torch.manual_seed(3)
    got = env.rollout(30, break_when_any_done=False)
    assert got["next", "done"].sum() > 0  # boats did reset on the way
    torch.manual_seed(3)
    ref.maybe_reset = lambda td: EnvBase.maybe_reset(ref, td)
    want = ref.rollout(30, break_when_any_done=False)
    for key in want.keys(True, True):
        assert torch.equal(got[key], want[key]), key
