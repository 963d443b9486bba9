"""The rollout planner (``vo_rollout``, ``vo_colregs_rollout``): it is its base planner wherever the
base's predicted future is clear, it finds a way where the base's ends in a collision, the model's
vessels hold their course and speed, the env and a stateful base are left as a base step leaves
them, and its settings are checked."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from usv_torchrl.controllers.colregs_vo import ColregsVelocityObstaclePolicy
from usv_torchrl.controllers.rollout import RolloutPlanner, predicted_scenarios
from usv_torchrl.controllers.traffic import traffic_env_options
from usv_torchrl.envs.first_episode import make_suite_env, suite_rollout
from usv_torchrl.evaluate import default_env_options
from usv_torchrl.scenario import Circle, Scenario, Vessel

#: an island on the straight line from start to goal
ISLAND = Scenario(size=(20, 20), start=(2, 10), goal=(18, 10), name="island",
                  obstacles=(Circle((9, 10), 1.5),)).validate()
CROSSING = Scenario(size=(20, 20), start=(2, 10), goal=(18, 10), name="crossing",
                    vessels=(Vessel((10, 2), 90, 0.8, 0.5, "constant"),
                             Vessel((16, 16), None, 0.5, 0.5, "route", waypoints=((10, 16), (4, 18))))).validate()


class GoalSeeker(TensorDictModuleBase):
    """A base blind to obstacles: full throttle, turning toward the goal (its bearing in the boat frame)."""

    in_keys = ["observation"]
    out_keys = ["action"]

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        obs = td.get("observation")
        bearing = torch.atan2(obs[:, 3], obs[:, 2])
        td.set("action", torch.stack(((2.0 * bearing).clamp(-1, 1), torch.ones_like(bearing)), -1))
        return td


@pytest.fixture(autouse=True)
def _no_grad():
    with torch.no_grad():
        yield


def test_the_models_vessels_hold_course_and_speed():
    (model,) = predicted_scenarios([CROSSING])
    assert [v.behaviour for v in model.vessels] == ["constant", "constant"]
    assert model.vessels[0] == CROSSING.vessels[0]
    assert model.vessels[1].waypoints == () and model.vessels[1].heading_deg == 0.0
    assert model.vessels[1].start == CROSSING.vessels[1].start and model.vessels[1].speed == 0.5
    assert model.obstacles == CROSSING.obstacles and model.goal == CROSSING.goal


def test_it_finds_a_way_round_where_its_base_collides():
    env = make_suite_env([ISLAND], default_env_options())
    _, alone = suite_rollout(GoalSeeker(), env)
    assert alone["collision"].tolist() == [True]
    env = make_suite_env([ISLAND], default_env_options())
    _, planned = suite_rollout(RolloutPlanner(env, GoalSeeker()), env)
    assert planned["success"].tolist() == [True] and planned["collision"].tolist() == [False]


def test_it_is_its_base_where_the_base_is_predicted_clear_and_leaves_the_env_as_it_was():
    maps = [ISLAND, CROSSING]
    options = traffic_env_options("vo_colregs_rollout", default_env_options())
    env = make_suite_env(maps, options)
    twin = make_suite_env(maps, options)  # the base alone, stepped beside it
    planner = RolloutPlanner(env, ColregsVelocityObstaclePolicy.from_env(env, current_aware=True))
    base = ColregsVelocityObstaclePolicy.from_env(twin, current_aware=True)
    td, td_twin = env.reset(), twin.reset()
    compared = 0
    for _ in range(40):
        before = env.get_sim_state()
        action = planner(td.clone()).get("action")
        after = env.get_sim_state()
        assert all(torch.equal(before[k], after[k]) for k in before if k != "_rng")  # the model is apart
        base_action = base(td_twin.clone()).get("action")
        clear = ~planner.searched
        assert torch.equal(action[clear], base_action[clear])
        # the stateful base's tracks: as one step of the base alone left them
        for key, value in base.get_tracks().items():
            assert torch.equal(planner.base.get_tracks()[key], value), key
        compared += int(clear.sum())
        if planner.searched.any():  # the two runs part here
            break
        td = env.step(td.set("action", action))["next"]
        td_twin = twin.step(td_twin.set("action", base_action))["next"]
    assert compared >= 40  # both boats sailed as the base for a while


def test_the_search_starts_from_the_committed_sequence_and_the_base():
    env = make_suite_env([ISLAND], default_env_options())
    planner = RolloutPlanner(env, GoalSeeker(), horizon=5, samples=14)
    committed = torch.full((3, 5, 2), 0.25)
    noise = planner.candidates(committed)
    assert noise.shape == (3, 14, 5, 2)
    assert torch.equal(noise[:, 0], committed) and torch.equal(noise[:, 1], torch.zeros(3, 5, 2))
    biases = torch.tensor(RolloutPlanner.BIASES)
    assert torch.equal(noise[0, 2:12], biases.view(-1, 1, 2).expand(-1, 5, 2))
    held = noise[:, 13]  # the second random candidate is held over blocks of 4 steps
    assert torch.equal(held[:, 1:4], held[:, :1].expand(-1, 3, -1))


class PortTurner(TensorDictModuleBase):
    """A base that keeps turning to port at full throttle (what rules 14-15 forbid a give-way vessel)."""

    in_keys = ["observation"]
    out_keys = ["action"]

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        obs = td.get("observation")
        td.set("action", torch.stack((torch.full_like(obs[:, 0], 0.3), torch.ones_like(obs[:, 0])), -1))
        return td


def test_a_port_turn_while_giving_way_is_searched_and_turned_less():
    options = traffic_env_options("vo_colregs_rollout", default_env_options())
    env = make_suite_env([CROSSING], options)  # its first vessel crosses from starboard: the boat gives way
    assert env.config.colregs_port_turn_penalty == 0.0  # the env the boat sails is not changed
    planner = RolloutPlanner(env, PortTurner(), port_turn_cost=20.0)
    assert planner.model.config.colregs_port_turn_penalty == -1.0  # the model's give-way term, on
    action = planner(env.reset()).get("action")
    assert planner.searched.tolist() == [True]  # the committed (base's) future turns to port while giving way
    assert action[0, 0] < 0.3  # the chosen first action turns less to port than the base
    assert RolloutPlanner(env, PortTurner()).model.config.colregs_port_turn_penalty == 0.0


def test_the_planner_is_reproducible():
    def sail():
        env = make_suite_env([ISLAND], default_env_options())
        td, _ = suite_rollout(RolloutPlanner(env, GoalSeeker(), seed=3), env)
        return td.get("action")

    assert torch.equal(sail(), sail())


@pytest.mark.parametrize("kwargs, message", [
    (dict(samples=11), "samples must be an int >= 12, got 11"),
    (dict(horizon=0), "horizon must be an int >= 1, got 0"),
    (dict(block=1.5), "block must be an int >= 1, got 1.5"),
    (dict(noise_std=-0.1), "noise_std must be >= 0, got -0.1"),
    (dict(port_turn_cost=-1.0), "port_turn_cost must be >= 0, got -1.0"),
    (dict(rows=20), r"rows must be at least the env's 2 boats and samples \(32\), got 20"),
])
def test_bad_settings_are_refused(kwargs, message):
    env = make_suite_env([ISLAND, CROSSING], default_env_options())
    with pytest.raises(ValueError, match=message):
        RolloutPlanner(env, GoalSeeker(), **kwargs)


def test_the_look_ahead_planner_as_demonstrator_labels_what_it_would_sail():
    from usv_torchrl.algorithms.imitation import EXPERT_KEY, Demonstrator, ImitationConfig
    from usv_torchrl.controllers.velocity_obstacle import VelocityObstaclePolicy
    from usv_torchrl.errors import ConfigError

    options = traffic_env_options("vo_rollout", default_env_options())
    envs = [make_suite_env([CROSSING, ISLAND], options), make_suite_env([CROSSING, ISLAND], options)]
    demonstrator = Demonstrator(ImitationConfig(demonstrator="vo_rollout"), envs)
    labeller = demonstrator.labeller(envs[0])
    assert isinstance(labeller, RolloutPlanner) and labeller.out_keys == [EXPERT_KEY]
    td = envs[0].reset()
    labelled = labeller(td.clone())
    assert "action" not in labelled.keys()  # the label only: the learner acts
    base = VelocityObstaclePolicy.from_env(envs[0], current_aware=True)(td.clone()).get("action")
    clear = ~labeller.searched
    assert clear.any() and torch.equal(labelled.get(EXPERT_KEY)[clear], base[clear])
    with pytest.raises(ConfigError, match="algo.imitation.demonstrator must be one of path_follower, "
                                          "vo_rollout, got 'vo'"):
        Demonstrator(ImitationConfig(demonstrator="vo"), envs)
    plain = [make_suite_env([ISLAND], default_env_options())]
    with pytest.raises(ConfigError, match=r"demonstrator=vo_rollout needs vessel slots in the observation "
                                          r"\(env.k_vessels > 0\)"):
        Demonstrator(ImitationConfig(demonstrator="vo_rollout"), plain)
