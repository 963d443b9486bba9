"""The rules' duties tracked online (``usv_torchrl.controllers.colregs_duties``), on scripted tracks.

As in ``test_encounters.py``: the boat sails east from (0, 0) at 1 m/s, one step per second, and a
vessel of radius 0.3 crossing at 1 m/s meets it at (20, 0) at t = 20 s, so the TCPA at step t is
``20 - t``. The collision course is within the 30 m detection range and 30 s from step 0, so the
online duty begins there (the metrics' beginning is the risk at TCPA 15 s, step 5; holding from
step 0 keeps that too), and a stand-on boat may act from step 10 (TCPA 10 s).
"""

from __future__ import annotations

import inspect
import math
from types import SimpleNamespace

import pytest
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from usv_torchrl.controllers.colregs_duties import ColregsDuties
from usv_torchrl.controllers.colregs_vo import ColregsVelocityObstaclePolicy
from usv_torchrl.controllers.rollout import RolloutPlanner
from usv_torchrl.controllers.traffic import traffic_env_options
from usv_torchrl.envs.colregs import Encounter
from usv_torchrl.envs.first_episode import make_suite_env
from usv_torchrl.envs.usv_env import USVEnvConfig
from usv_torchrl.evaluate import default_env_options
from usv_torchrl.evaluation.encounters import EncounterRules
from usv_torchrl.scenario import Scenario, Vessel


def vessel_from(course_deg: float, meet=(20.0, 0.0), at: float = 20.0) -> Vessel:
    """A vessel at 1 m/s on ``course_deg`` that reaches ``meet`` at ``at`` s."""
    c = math.radians(course_deg)
    return Vessel((meet[0] - at * math.cos(c), meet[1] - at * math.sin(c)), course_deg, 1.0, 0.3)


def scripted(vessels: list[Vessel], headings: dict[int, float] | None = None):
    """``(duties, states)``: a duty tracker for one boat among ``vessels`` and the sim states of the
    scripted tracks, steps 0-24 (the boat's heading in rad from ``headings`` {step: rad}, 0 otherwise;
    its positions stay on the x axis: only the bookkeeping of headings is checked with them)."""
    scenario = SimpleNamespace(vessels=vessels)
    env = SimpleNamespace(limits=USVEnvConfig().kinematics, device="cpu", scenarios=[scenario])
    duties = ColregsDuties(env)
    states, heading = [], 0.0
    for t in range(25):
        heading = (headings or {}).get(t, heading)
        q = [[v.start[0] + t * math.cos(math.radians(v.heading_deg)),
              v.start[1] + t * math.sin(math.radians(v.heading_deg))] for v in vessels]
        states.append({
            "_position": torch.tensor([[float(t), 0.0]]), "_heading": torch.tensor([heading]),
            "_speed": torch.tensor([1.0]), "_steps": torch.tensor([t]), "_map_index": torch.tensor([0]),
            "_vessel_position": torch.tensor([q]),
            "_vessel_heading": torch.tensor([[math.radians(v.heading_deg) for v in vessels]]),
        })
    return duties, states


def test_the_thresholds_are_the_metrics():
    defaults = EncounterRules()
    params = inspect.signature(ColregsDuties.__init__).parameters
    for name in ("detection_range", "risk_horizon", "escape_horizon", "safety_domain", "action_distance",
                 "stand_on_action_time"):
        assert params[name].default == getattr(defaults, name), name


def test_a_stand_on_boat_holds_until_action_is_permitted():
    duties, states = scripted([vessel_from(-90.0)])  # from the port side: the boat stands on
    for t, state in enumerate(states[:12]):
        duties.update(state)
        required, heading, speed, steps = duties.hold()
        assert required.tolist() == [t < 10], t  # state 10: TCPA 10 s with the risk left, action permitted
        if t < 10:
            assert (heading.item(), speed.item()) == (0.0, 1.0)
            # the held line reaches the first permitted state (TCPA 10 s) after 10 - t steps
            assert steps.tolist() == [10 - t], t
        else:
            assert steps.tolist() == [0]


def test_keeping_out_of_the_way_of_another_suspends_the_hold_and_moves_its_course():
    # a vessel from starboard passes 0.5 m off at step 8 (give way: the boat keeps out of its way
    # until the pass); the boat's heading is 0.05 rad from step 5 on
    give_way = Vessel((8.0, -7.5), 90.0, 1.0, 0.3)
    duties, states = scripted([vessel_from(-90.0), give_way], headings={5: 0.05})
    for t, state in enumerate(states[:11]):
        duties.update(state)
        required, heading, _, _ = duties.hold()
        # the range to the give-way vessel opens after step 8: its encounter is passed at state 9;
        # action is permitted from state 10 (TCPA 10 s)
        assert required.tolist() == [t == 9], t
        if t == 9:  # the course to keep is the one after the suspension, not the beginning's
            assert heading.item() == pytest.approx(0.05)


def test_a_keep_out_duty_suspends_a_hold_only_once_its_risk_has_come():
    # from port, the boat stands on: within 30 m from step 9 (TCPA 21 s), action permitted at TCPA 10 s;
    # from starboard, the boat gives way: within 30 m from step 4 (TCPA 21 s), a risk from step 10
    stand_on, give_way = vessel_from(-90.0, meet=(30.0, 0.0), at=30.0), vessel_from(90.0, meet=(25.0, 0.0), at=25.0)
    duties, states = scripted([stand_on, give_way])
    required = []
    for state in states[:12]:
        duties.update(state)
        required.append(bool(duties.hold()[0]))
    assert duties.state["begun"][0].tolist() == [True, True]
    # the hold from its beginning until the give-way vessel becomes a risk (the metrics' beginning
    # of that encounter), then suspended by the duty to keep out of its way
    assert required == [False] * 9 + [True] + [False] * 2


def test_a_role_that_differs_where_the_risk_comes_is_taken_then():
    # from starboard (give way) within 30 m at step 0, a risk from step 5 (TCPA 15 s); the boat's
    # heading 1 rad to starboard from step 3 puts the vessel on its port side: crossing, stand-on
    duties, states = scripted([vessel_from(90.0)], headings={3: -1.0})
    roles = []
    for state in states[:7]:
        duties.update(state)
        roles.append(Encounter(int(duties.state["role"][0, 0])))
    give_way, stand_on = Encounter.CROSSING_GIVE_WAY, Encounter.CROSSING_STAND_ON
    assert roles == [give_way] * 5 + [stand_on] * 2  # the metrics' class: the one at the risk's first step
    d = duties.passing()
    assert (d["ref_heading"].item(), d["begin_heading"].item()) == (-1.0, -1.0)  # that state's course


def test_an_episodes_first_state_is_judged_with_its_first_steps_velocity():
    # the boat at rest at step 0, then along the x axis at 1 m/s; a vessel from port meets it at
    # (20, 0) at 20 s: no collision course at 0.8 m/s (full ahead from rest: the estimate at step 0,
    # CPA clearance 2.8 m), one at the 1 m/s its first step sailed (as the metrics take state 0's)
    duties, states = scripted([vessel_from(-90.0)], headings={1: 0.1})
    states[0]["_speed"] = torch.tensor([0.0])
    duties.update(states[0])
    assert duties.state["begun"].tolist() == [[False]]
    duties.update(states[1])
    d = duties.passing()
    # begun at step 0, with its course (0, not step 1's 0.1 rad) and its first step's speed
    assert d["begun"].tolist() == [[True]] and d["role"].tolist() == [[int(Encounter.CROSSING_STAND_ON)]]
    assert (d["begin_heading"].item(), d["ref_heading"].item()) == (0.0, 0.0)
    assert d["ref_speed"].item() == pytest.approx(1.0)
    # a vessel on a collision course with the boat full ahead from rest is begun at step 0 at once
    early, at_rest = scripted([vessel_from(-90.0, meet=(16.0, 0.0))])
    at_rest[0]["_speed"] = torch.tensor([0.0])
    early.update(at_rest[0])
    assert early.state["begun"].tolist() == [[True]]


def test_no_port_turn_from_the_beginnings_course_until_the_pass():
    overtaken = Vessel((-10.0, 0.5), 0.0, 2.0, 0.3)  # faster, from astern: the boat is overtaken
    duties, states = scripted([vessel_from(90.0), overtaken], headings={3: 0.2})
    for t, state in enumerate(states[:23]):
        duties.update(state)
        passing = duties.passing()
        # the give-way encounter (from starboard) until its pass at step 20 (passed at state 21)
        assert passing["no_port"][0].tolist() == [t <= 20, False], t
        # the course of step 0, the beginning (kept where the risk comes, at step 5)
        assert passing["begin_heading"][0, 0].item() == 0.0
        assert passing["clearance"][0, 0].item() == pytest.approx(math.dist(
            state["_position"][0].tolist(), state["_vessel_position"][0, 0].tolist()) - 0.3)


def test_the_duties_start_over_with_each_episode():
    duties, states = scripted([vessel_from(-90.0)])
    for state in states[:3]:
        duties.update(state)
    again = dict(states[12], _steps=torch.tensor([0]))  # a new episode at step 12's geometry
    duties.update(again)
    assert duties.state["begun"].tolist() == [[True]]  # begun afresh (TCPA 8 s)
    assert duties.hold()[0].tolist() == [False]  # and permitted at once: TCPA <= 10 s with the risk


class PortTurner(TensorDictModuleBase):
    """A base that sails straight on at full throttle for ``after`` steps, then turns to port."""

    in_keys = ["observation", "step_count"]
    out_keys = ["action"]

    def __init__(self, after: int = 0):
        super().__init__()
        self.after = after

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        obs, step = td.get("observation"), td.get("step_count").reshape(-1)
        steer = torch.where(step >= self.after, 0.3, 0.0)
        td.set("action", torch.stack((steer, torch.ones_like(obs[:, 0])), -1))
        return td


class HoldingPortTurner(PortTurner):
    """The port turner with the COLREG planner's ``command`` (what a hold is sailed with)."""

    def __init__(self, env, after: int = 0):
        super().__init__(after)
        self.planner = ColregsVelocityObstaclePolicy.from_env(env)

    def command(self, obs, heading, speed):
        return self.planner.command(obs, heading, speed)


#: a vessel from the port side on a collision course with the boat on its way east (CPA about
#: 0.7 m between centres some 20 s ahead)
STAND_ON = Scenario(size=(40, 40), start=(2, 20), goal=(38, 20), name="stand_on",
                    vessels=(Vessel((22, 39), -90, 1.0, 0.5),)).validate()


def test_the_planner_keeps_a_stand_on_hold_where_its_base_would_turn():
    options = traffic_env_options("vo_colregs_rollout", default_env_options())

    def sail(stand_on):
        env = make_suite_env([STAND_ON], options)
        planner = RolloutPlanner(env, HoldingPortTurner(env, after=4), stand_on=stand_on)
        td, held, headings = env.reset(), [], []
        for _ in range(8):
            td = planner(td)
            held.append(bool(planner.held[0]))
            td = env.step(td)["next"]
            headings.append(float(td.get("heading").reshape(-1)[0]))
        return held, headings, planner

    held, headings, planner = sail(True)
    assert all(held[2:])  # the duty begins once the boat is under way, and lasts (TCPA > 10 s)
    ref = planner.duty.state["ref_heading"][0, 0].item()
    assert max(abs(h - ref) for h in headings) < math.radians(10.0)
    _, turned, _ = sail(False)
    assert turned[-1] - turned[0] > math.radians(10.0)  # the base alone turns to port


def test_a_port_turn_of_an_encounters_course_is_searched_and_turned_less():
    options = traffic_env_options("vo_colregs_rollout", default_env_options())
    # a vessel from starboard heading for where the boat, at rest, is after 15 s full ahead from its
    # first step (0.8 m/s: the first state's velocity, as the metrics take it): it gives way from step 0
    give_way = Scenario(size=(40, 40), start=(2, 20), goal=(38, 20), name="give_way",
                        vessels=(Vessel((14, 5), 90, 1.0, 0.5),)).validate()
    env = make_suite_env([give_way], options)
    planner = RolloutPlanner(env, PortTurner(), no_port_cost=20.0)
    action = planner(env.reset()).get("action")
    passing = planner.duty.passing()
    assert passing["no_port"].tolist() == [[True]] and passing["begin_heading"].tolist() == [[0.0]]
    assert planner.searched.tolist() == [True] and action[0, 0] < 0.3
    assert RolloutPlanner(env, PortTurner()).duty is None  # no duties asked for


def test_an_encounter_that_begins_in_the_models_future_is_kept_there():
    env = make_suite_env([STAND_ON], traffic_env_options("vo_colregs_rollout", default_env_options()))
    duties = RolloutPlanner(env, PortTurner(), no_port_cost=20.0).duty
    env.reset()
    duties.update(env.get_sim_state())  # at rest: the vessel passes ahead, no collision course yet
    d = duties.passing()
    assert d["begun"].tolist() == [[False]]
    # the boat under way at 1 m/s along the x axis, one step on: the collision course begins there
    p, q = d["p"] + torch.tensor([[1.0, 0.0]]), env.get_sim_state()["_vessel_position"] + d["w"]
    after = duties.advance(d, p, torch.tensor([0.0]), q)
    assert after["begun"].tolist() == [[True]] and after["no_port"].tolist() == [[True]]  # stand-on crossing
    assert after["begin_heading"].tolist() == [[0.0]] and after["passed"].tolist() == [[False]]
    assert after["clearance"][0, 0].item() == pytest.approx(float((q[0, 0] - p[0]).norm()) - 0.5)


def test_duties_are_refused_or_skipped_where_they_cannot_apply():
    options = traffic_env_options("vo_colregs_rollout", default_env_options())
    env = make_suite_env([STAND_ON], options)
    with pytest.raises(ValueError, match=r"stand_on needs a base with command\(observation, heading, speed\)"):
        RolloutPlanner(env, PortTurner(), stand_on=True)
    with pytest.raises(ValueError, match="no_port_cost must be >= 0, got -1.0"):
        RolloutPlanner(env, PortTurner(), no_port_cost=-1.0)
    with pytest.raises(ValueError, match="pass_side_cost must be >= 0, got -1.0"):
        RolloutPlanner(env, PortTurner(), pass_side_cost=-1.0)
    plain = make_suite_env([Scenario(size=(20, 20), start=(2, 10), goal=(18, 10)).validate()], options)
    assert RolloutPlanner(plain, HoldingPortTurner(plain), stand_on=True, no_port_cost=20.0).duty is None
    with pytest.raises(ValueError, match="ColregsDuties needs maps with vessels"):
        ColregsDuties(plain)


def test_passing_ahead_of_a_vessel_the_boat_gives_way_to_is_counted_at_the_pass():
    # a vessel crossing from starboard at 0.7 m/s that the boat, straight on at full speed, passes
    # ahead of (about 0.5 m of hull clearance, its centre 0.6 m astern of the boat's track): once,
    # at the closest approach, whatever the vessel's side after it
    options = traffic_env_options("vo_colregs_rollout", default_env_options())
    ahead = Scenario(size=(40, 40), start=(2, 20), goal=(38, 20), name="ahead",
                     vessels=(Vessel((13, 11), 90, 0.7, 0.5),)).validate()
    env = make_suite_env([ahead], options)
    td = env.reset()
    for _ in range(3):
        td = env.step(td.set("action", torch.tensor([[0.0, 1.0]])))["next"]
    straight = PortTurner(after=1000)

    def future(cost):
        planner = RolloutPlanner(env, straight, pass_side_cost=cost, horizon=25)
        state = env.get_sim_state()
        planner.duty.update(state)
        rows = torch.zeros(planner.rows, dtype=torch.long)
        duties = {k: v[rows] for k, v in planner.duty.passing().items()}
        assert duties["role"][0].tolist() == [int(Encounter.CROSSING_GIVE_WAY)]
        return planner.simulate(state, td, rows, torch.zeros(planner.rows, 25, 2), duties=duties)

    cheap, costly = future(10.0), future(50.0)
    assert cheap.wrong_side[0].item() == costly.wrong_side[0].item() == 1.0
    assert costly.score[0].item() == pytest.approx(cheap.score[0].item() - 40.0)


def test_the_colregs_look_ahead_builtin_keeps_the_duties():
    from usv_torchrl.controllers.traffic import VO_COLREGS_ROLLOUT, traffic_policy

    env = make_suite_env([STAND_ON], traffic_env_options("vo_colregs_rollout", default_env_options()))
    planner = traffic_policy("vo_colregs_rollout", env)
    assert isinstance(planner.duty, ColregsDuties) and planner.stand_on
    assert (planner.no_port_cost, planner.pass_side_cost, planner.near_miss_cost, planner.port_turn_cost) == (
        VO_COLREGS_ROLLOUT["no_port_cost"], VO_COLREGS_ROLLOUT["pass_side_cost"], VO_COLREGS_ROLLOUT["near_miss_cost"],
        VO_COLREGS_ROLLOUT["port_turn_cost"])
    assert traffic_policy("vo_rollout", env).duty is None  # the plain look-ahead keeps no duties
