"""The shipped generalists load, plan, and say how they were trained.

``models/generalist.pt`` is the route-guided policy (``+experiment=generalist``),
``models/generalist_local.pt`` the first, local-only one (``+experiment=generalist_local``),
``models/generalist_traffic.pt`` the route-guided one trained among vessels (``+experiment=generalist_traffic``),
``models/generalist_water.pt`` the one trained among vessels and currents on the VO prior
(``+experiment=generalist_water``).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from usv_torchrl.agents.residual import ResidualActor
from usv_torchrl.evaluate import load_actor
from usv_torchrl.training.checkpoint import ACTOR_FORMAT

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "generalist.pt"
#: file -> (algo name, env guidance) it was trained with
SHIPPED = {"generalist.pt": ("generalist_route", "route"), "generalist_local.pt": ("generalist", "none"),
           "generalist_traffic.pt": ("generalist_traffic", "route"),
           "generalist_water.pt": ("generalist_water", "route")}


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_the_file_is_small_and_holds_only_the_actor(name):
    path = ROOT / "models" / name
    assert path.stat().st_size < 2_000_000
    state = torch.load(path, weights_only=False)
    assert state["format"] == ACTOR_FORMAT
    # the first release's files have no header (they still load, tests/test_model_files.py); later ones do
    keys = {"format", "config", "observation_dim", "env_options", "scenario", "actor", "trained"}
    assert set(state) - {"header"} == keys
    algo, guidance = SHIPPED[name]
    assert state["config"]["algo"]["name"] == algo
    assert state["env_options"].get("guidance", "none") == guidance
    assert "note" in state["trained"] and state["trained"]["counters"]["frames"] > 0


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_it_rebuilds_as_the_residual_actor_with_bounded_actions(name):
    actor, state = load_actor(ROOT / "models" / name)
    assert isinstance(actor, ResidualActor)
    from tensordict import TensorDict

    obs = torch.randn(7, state["observation_dim"])
    a = actor(TensorDict({"observation": obs}, [7]))["action"]
    assert a.shape == (7, 2) and a.abs().max() <= 1.0


def test_the_traffic_model_sees_three_vessels_through_the_moving_potential_field():
    from usv_torchrl.controllers.moving_potential_field import MovingPotentialFieldPolicy

    actor, state = load_actor(ROOT / "models" / "generalist_traffic.pt")
    assert state["env_options"]["k_vessels"] == 3 and not state["env_options"].get("observe_current", False)
    assert isinstance(actor.prior, MovingPotentialFieldPolicy) and (actor.prior.k, actor.prior.k_vessels) == (8, 3)
    assert state["header"]["observation"]["k_vessels"] == 3 and state["config"]["algo"]["residual"]["enabled"]


def test_the_water_model_sees_eight_vessels_and_the_current_through_the_velocity_obstacle_planner_over_ground():
    from usv_torchrl.controllers.velocity_obstacle import VelocityObstaclePolicy

    actor, state = load_actor(ROOT / "models" / "generalist_water.pt")
    assert state["env_options"]["k_vessels"] == 8 and state["env_options"]["observe_current"] is True
    assert isinstance(actor.prior, VelocityObstaclePolicy) and (actor.prior.k, actor.prior.k_vessels) == (8, 8)
    assert actor.prior.current_aware  # the vo_current planner: its velocities judged over ground
    assert actor.in_keys == ["observation"]  # trained on cached priors, it computes its own when it plans
    residual = state["config"]["algo"]["residual"]
    assert residual["prior"] == "velocity_obstacle" and residual["cache_prior"] is True
    assert state["header"]["observation"]["dim"] == state["observation_dim"] == actor.prior.observation_dim


@pytest.mark.e2e
def test_it_plans_on_a_user_map_from_the_command_line(tmp_path):
    user_map = tmp_path / "my_map.yaml"
    user_map.write_text(
        "name: my_map\nsize: [16, 12]\nstart: [1, 6]\ngoal: [15, 6]\n"
        "obstacles:\n- circle: {center: [8, 6], radius: 1.5}\n"
    )
    out = subprocess.run(
        [sys.executable, "-m", "usv_torchrl.evaluate", f"checkpoint={MODEL}", f"scenario_file={user_map}",
         f"out_dir={tmp_path / 'eval'}"],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["success"] is True  # around the circle and into the goal
    assert result["path_ratio"] < 1.2
