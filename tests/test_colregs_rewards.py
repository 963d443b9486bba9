"""The optional COLREG reward terms (``usv_torchrl.envs.rewards.COLREG_REWARD_TERMS``) on a scripted step."""

from __future__ import annotations

import math

import pytest
import torch

from usv_torchrl.envs import USVEnv
from usv_torchrl.envs.rewards import COLREG_REWARD_TERMS, REWARD_TERMS
from usv_torchrl.errors import ConfigError
from usv_torchrl.scenario import Scenario, Vessel


def _map(*vessels: Vessel) -> Scenario:
    return Scenario(size=(20, 20), start=(4, 10), goal=(18, 10), vessels=vessels).validate()


#: A: a still vessel that the boat passes 1.062 m clear of its hull (sqrt(1 + 1.44) - 0.5);
#: B: the same 0.914 m clear (sqrt(2) - 0.5), inside the 1 m domain;
#: C: a vessel crossing from starboard (both at (10, 10) at t = 6): the boat must give way.
MAPS = [_map(Vessel((6.0, 11.2), 0, 0.0, 0.5)), _map(Vessel((6.0, 11.0), 0, 0.0, 0.5)),
        _map(Vessel((10.0, 4.0), 90, 1.0, 0.5))]


def _step(action, **options):
    env = USVEnv(MAPS, batch_size=[3], initial_heading=0.0, min_speed=0.2, **options)
    td = env.reset()
    env._speed = torch.ones(3)  # under way at full speed, heading east
    return env.step(td.set("action", torch.tensor(action)))["next"]


def test_colreg_terms_by_hand():
    nxt = _step([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]], colregs_port_turn_penalty=-2.0, vessel_domain_penalty=-0.5)
    terms = {k: nxt["reward_terms", k][:, 0].tolist() for k in COLREG_REWARD_TERMS}
    # C turns 20 deg (one step at the angular acceleration limit) to port while giving way: -2 x 0.349 rad
    assert terms["colregs_port_turn"] == pytest.approx([0.0, 0.0, -2.0 * math.radians(20.0)], abs=1e-6)
    assert terms["vessel_domain"] == [0.0, -0.5, 0.0]
    assert not nxt["collision"].any()
    total = sum(nxt["reward_terms", k] for k in REWARD_TERMS + COLREG_REWARD_TERMS)
    assert torch.allclose(nxt["reward"], total)


def test_a_starboard_turn_costs_nothing_and_the_terms_are_off_by_default():
    on = _step([[0.0, 0.0], [0.0, 0.0], [-1.0, 0.0]], colregs_port_turn_penalty=-2.0)
    assert on["reward_terms", "colregs_port_turn"][:, 0].tolist() == [0.0, 0.0, 0.0]
    off = _step([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    for k in COLREG_REWARD_TERMS:
        assert off["reward_terms", k][:, 0].tolist() == [0.0, 0.0, 0.0]
    plain = _step([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]], colregs_port_turn_penalty=0.0)
    assert torch.equal(off["reward"], plain["reward"])


def test_maps_without_vessels_have_no_colreg_terms():
    env = USVEnv(Scenario(size=(20, 20), start=(4, 10), goal=(18, 10)).validate(), batch_size=[1],
                 colregs_port_turn_penalty=-2.0)
    nxt = env.step(env.reset().set("action", torch.zeros(1, 2)))["next"]
    assert set(nxt["reward_terms"].keys()) == set(REWARD_TERMS)


def test_vessel_domain_is_validated():
    with pytest.raises(ConfigError, match=r"vessel_domain must be >= 0, got -1"):
        USVEnv(MAPS[0], batch_size=[1], vessel_domain=-1.0)
