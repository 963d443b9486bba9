"""benchmarks/critic_gate.py: the residual actor's action only where its critic values it above the prior's."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule

from usv_torchrl.evaluate import load_actor
from usv_torchrl.train import train
from usv_torchrl.training.factories import load_config

from conftest import TINY_RUN

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("critic_gate", ROOT / "benchmarks" / "critic_gate.py")
critic_gate = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(critic_gate)


class _Residual(torch.nn.Module):
    """Prior (0.1, 0.1); residual actor: prior + a per-row correction (the first observation feature)."""

    def prior_actions(self, obs):
        return torch.full((*obs.shape[:-1], 2), 0.1)

    def forward(self, td):
        obs = td.get("observation")
        return td.set("action", self.prior_actions(obs) + obs[..., :1])


# Q(s, a) = a_0 + a_1: the correction c gains 2c in value
_CRITIC = TensorDictModule(lambda obs, a: a.sum(-1, keepdim=True), ["observation", "action"], ["state_action_value"])


@pytest.mark.parametrize("margin, chosen", [(-math.inf, [True, True, True]), (math.inf, [False, False, False]),
                                            (0.0, [True, False, True]), (0.5, [False, False, True])])
def test_the_gate_overrides_where_the_value_gained_exceeds_the_margin(margin, chosen):
    obs = torch.tensor([[0.1, 7.0], [-0.2, 7.0], [0.4, 7.0]])  # value gained: 0.2, -0.4, 0.8
    gate = critic_gate.CriticGatedActor(_Residual(), _CRITIC, margin)
    action = gate(TensorDict({"observation": obs}, [3]))["action"]
    full = torch.tensor([[0.2, 0.2], [-0.1, -0.1], [0.5, 0.5]])
    expected = torch.where(torch.tensor(chosen).unsqueeze(-1), full, torch.full((3, 2), 0.1))
    torch.testing.assert_close(action, expected)
    assert (gate.steps, gate.overridden) == (3, sum(chosen))


def test_the_fallback_gate_corrects_only_where_the_prior_found_no_admissible_candidate():
    class Prior:  # the planner's interface (VelocityObstaclePolicy): choose, then command
        def choose(self, obs):  # admissible where the second feature is positive
            return None, None, obs[..., 1] > 0

        def command(self, obs, heading, speed):  # the prior's action, as _Residual.prior_actions
            return torch.full((*obs.shape[:-1], 2), 0.1)

    actor = _Residual()
    actor.prior = Prior()
    obs = torch.tensor([[0.3, 1.0], [0.3, -1.0]])
    gate = critic_gate.CriticGatedActor(actor, _CRITIC, critic_gate.FALLBACK)
    action = gate(TensorDict({"observation": obs}, [2]))["action"]
    torch.testing.assert_close(action, torch.tensor([[0.1, 0.1], [0.4, 0.4]]))
    assert (gate.steps, gate.overridden) == (2, 1) and critic_gate._label(critic_gate._margin("fallback")) == "fallback"


def test_other_critics_veto_with_the_smallest_gain():
    # a second critic that values the correction negatively on row 0: there the gate keeps the prior
    veto = TensorDictModule(lambda obs, a: (a.sum(-1, keepdim=True) - 0.2) * torch.where(obs[..., :1] > 0.15, 1, -1),
                            ["observation", "action"], ["state_action_value"])
    obs = torch.tensor([[0.1, 7.0], [0.4, 7.0]])  # own critic's gains 0.2, 0.8; the other's -0.2, 0.8
    gate = critic_gate.CriticGatedActor(_Residual(), _CRITIC, 0.0, others=[veto])
    action = gate(TensorDict({"observation": obs}, [2]))["action"]
    torch.testing.assert_close(action, torch.tensor([[0.1, 0.1], [0.5, 0.5]]))


def test_the_gate_clips_both_actions_to_the_bounds():
    obs = torch.tensor([[5.0, 0.0]])  # prior + 5: beyond the action bounds
    action = critic_gate.CriticGatedActor(_Residual(), _CRITIC, -math.inf)(TensorDict({"observation": obs}, [1]))
    assert torch.equal(action["action"], torch.ones(1, 2))


@pytest.mark.e2e
def test_load_run_rebuilds_the_trained_actor_and_critic(tmp_path):
    train(load_config(overrides=[*TINY_RUN, "algo.residual.enabled=true", "algo.warmup_frames=0", "env.k_nearest=3",
                                 "algo.actor_start_updates=2", "episodes=6", "eval.interval_episodes=100",
                                 "logger=none", f"run_dir={tmp_path}"]))
    actor, critic, options = critic_gate.load_run(str(tmp_path))
    shipped, state = load_actor(tmp_path)
    assert options == state["env_options"]
    obs = torch.randn(16, int(state["observation_dim"]))
    with torch.no_grad():
        torch.testing.assert_close(actor(TensorDict({"observation": obs}, [16]))["action"],
                                   shipped(TensorDict({"observation": obs}, [16]))["action"], rtol=0, atol=0)
    trained = {k: v for k, v in state["algorithm"]["loss"].items() if k.startswith("value_network_params.")}
    loaded = dict(critic.named_parameters())
    assert trained and len(trained) == len(loaded)
    for name, value in loaded.items():  # the online critic's weights, as the run left them
        assert any(torch.equal(value, t) for t in trained.values()), name
