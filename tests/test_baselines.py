"""The traffic baselines (vo, vo_colregs, apf_moving, path_follower_replan): a scripted head-on
vessel that the plain apf / path_follower hit, the goal on an empty map, the action limits, and
the pieces (time to collision, the vessel slots read back, the capsule) by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
import torch

from usv_torchrl.controllers.observation import vessel_slots
from usv_torchrl.controllers.replanning import track_capsules, vessel_capsule
from usv_torchrl.controllers.traffic import TRAFFIC_BUILTINS, traffic_env_options, traffic_policy
from usv_torchrl.controllers.velocity_obstacle import VelocityObstaclePolicy, disk_time_to_collision
from usv_torchrl.envs import USVEnv
from usv_torchrl.evaluate import BUILTIN_POLICIES, default_env_options, evaluate_suite
from usv_torchrl.evaluation.suite import make_suite_env
from usv_torchrl.scenario import Circle, Current, Scenario, Vessel

#: Open water, boat west -> east along y = 10, a vessel coming the other way on the same line.
EMPTY = Scenario(size=(20, 20), start=(2, 10), goal=(18, 10), name="empty").validate()
HEAD_ON = Scenario(size=(20, 20), start=(2, 10), goal=(18, 10), name="head_on",
                   vessels=(Vessel((19.5, 10), 180, 0.5, 0.5, "constant"),)).validate()


@pytest.fixture(autouse=True)
def _no_grad():
    with torch.no_grad():
        yield


def test_every_traffic_baseline_is_a_builtin_checkpoint_name():
    assert set(TRAFFIC_BUILTINS) == {"vo", "vo_colregs", "vo_current", "apf_moving", "path_follower_replan",
                                     "vo_rollout", "vo_colregs_rollout"}
    assert set(TRAFFIC_BUILTINS) <= set(BUILTIN_POLICIES)
    with pytest.raises(ValueError, match=r"unknown traffic baseline 'vvo' \(known: vo, vo_colregs"):
        traffic_env_options("vvo", {})


@pytest.mark.parametrize("plain", ["apf", "path_follower"])
def test_the_plain_baselines_hit_the_head_on_vessel(plain):
    result = evaluate_suite(plain, [HEAD_ON])
    assert result.outcomes == ["collision"] and result.per_map[0]["vessel_collision"]


@pytest.mark.parametrize("name", TRAFFIC_BUILTINS)
def test_traffic_baseline_avoids_the_head_on_vessel_and_reaches_the_goal(name):
    result = evaluate_suite(name, [HEAD_ON])
    assert result.outcomes == ["success"], result.per_map[0]
    assert not result.per_map[0]["vessel_collision"]


@pytest.mark.parametrize("name", TRAFFIC_BUILTINS)
def test_traffic_baseline_reaches_the_goal_on_an_empty_map(name):
    assert evaluate_suite(name, [EMPTY]).outcomes == ["success"]


@pytest.mark.parametrize("name", TRAFFIC_BUILTINS)
def test_traffic_baseline_actions_stay_within_the_limits(name):
    maps = [HEAD_ON, EMPTY]
    env = make_suite_env(maps, traffic_env_options(name, default_env_options()))
    td = env.rollout(60, traffic_policy(name, env), break_when_any_done=False)
    action = td.get("action")
    assert action.shape == (2, 60, 2) and action.abs().max() <= 1.0 and torch.isfinite(action).all()
    lim = env.limits
    assert td.get(("next", "speed")).max() <= lim.max_speed + 1e-6
    assert td.get(("next", "speed")).min() >= lim.min_speed - 1e-6
    assert td.get(("next", "angular_velocity")).abs().max() <= lim.max_angular_velocity + 1e-6


def test_disk_time_to_collision_by_hand():
    off = torch.tensor([[5.0, 0.0], [5.0, 2.0], [0.5, 0.0], [0.5, 0.0], [3.0, 4.0]])
    vel = torch.tensor([[-1.0, 0.0], [-1.0, 0.0], [-1.0, 0.0], [1.0, 0.0], [-0.6, -0.8]])
    t = disk_time_to_collision(off, vel, torch.tensor(1.0))
    # head on: |5 - t| = 1 at t = 4; passing 2 m abeam of a 1 m disk: never; inside and closing: 0;
    # inside and opening: never; straight at it from 5 m at 1 m/s: 4
    assert t.tolist() == pytest.approx([4.0, math.inf, 0.0, math.inf, 4.0])


def test_vessel_slots_read_back_positions_velocities_and_the_reach():
    sc = Scenario(size=(20, 20), start=(2, 10), goal=(18, 10), safety_radius=0.2,
                  vessels=(Vessel((8, 13), -90, 0.5, 0.6, "constant"),)).validate()
    env = USVEnv(sc, batch_size=[1], k_nearest=0, k_vessels=2, initial_heading=90.0)
    obs = env.reset()["observation"]
    ves = vessel_slots(obs, 0, 2, env.config.obs_scale, env.limits.max_speed)
    # boat heading north (90 deg), at rest: the vessel lies 6 m ahead (body x) and 3 m to starboard
    assert ves.offset[0, 0].tolist() == pytest.approx([3.0, -6.0], abs=1e-5)
    assert ves.relative_velocity[0, 0].tolist() == pytest.approx([-0.5, 0.0], abs=1e-6)
    assert ves.reach[0, 0].item() == pytest.approx(0.8, abs=1e-5)
    assert ves.valid[0].tolist() == [True, False]


def test_vo_candidates_are_the_one_step_dynamic_window():
    env = USVEnv(EMPTY, batch_size=[1], min_speed=0.2, k_nearest=0, k_vessels=0)
    vo = VelocityObstaclePolicy.from_env(env, n_headings=3, n_speeds=2)
    heading, speed, _ = vo.candidates(torch.tensor([0.5]), torch.tensor([math.radians(10.0)]))
    # omega 10 deg/s +- 20 within +-20: heading changes -10..20 deg; speed 0.5 +- 0.8 within [0.2, 1]
    assert torch.rad2deg(heading[0]).tolist() == pytest.approx([-10, -10, 5, 5, 20, 20], abs=1e-4)
    assert speed[0].tolist() == pytest.approx([0.2, 1.0] * 3)


def test_vo_rejects_the_straight_course_into_a_head_on_vessel_and_keeps_clear_of_obstacles():
    sc = Scenario(size=(20, 20), start=(2, 10), goal=(18, 10), obstacles=(Circle((4.5, 8.5), 0.5),),
                  vessels=(Vessel((12, 10), 180, 0.5, 0.5, "constant"),)).validate()
    env = USVEnv(sc, batch_size=[1], min_speed=0.2, k_nearest=1, k_vessels=1, initial_heading=0.0)
    obs = env.reset()["observation"]
    heading, _, admissible = VelocityObstaclePolicy.from_env(env).choose(obs)
    assert admissible.item()
    # straight ahead (0) meets the vessel within 8 s; the obstacle is to starboard, so the
    # admissible heading closest to the goal is a turn to port
    assert heading.item() > 0


#: EMPTY with a uniform current of 0.5 m/s from north to south, across the boat's line
CROSS_CURRENT = Scenario(size=(20, 20), start=(2, 10), goal=(18, 10), name="cross_current",
                         current=Current(uniform=(0.0, -0.5))).validate()


def test_vo_current_needs_the_flow_sensor():
    with pytest.raises(ValueError, match=r"^current_aware needs the flow sensor in the observation "
                                         r"\(env.observe_current=true\)$"):
        VelocityObstaclePolicy(0, 0, current_aware=True)
    with pytest.raises(ValueError, match="current_aware must be true or false, got 1"):
        VelocityObstaclePolicy(0, 0, observe_current=True, current_aware=1)
    assert traffic_env_options("vo_current", default_env_options())["observe_current"] is True
    assert traffic_env_options("vo", default_env_options())["observe_current"] is False


def test_vo_current_turns_into_a_cross_current_and_is_vo_without_one():
    env = USVEnv([CROSS_CURRENT, EMPTY], batch_size=[2], min_speed=0.2, k_nearest=0, k_vessels=0,
                 observe_current=True, initial_heading=0.0)
    obs = env.reset()["observation"]
    # the flow sensor in the boat frame (heading east): 0.5 m/s to starboard (-y), / max_speed 1
    assert obs[0, -2:].tolist() == pytest.approx([0.0, -0.5]) and obs[1, -2:].tolist() == [0.0, 0.0]
    plain, aware = VelocityObstaclePolicy.from_env(env), VelocityObstaclePolicy.from_env(env, current_aware=True)
    h_plain, _, _ = plain.choose(obs)
    h_aware, _, _ = aware.choose(obs)
    # the goal dead ahead: the plain VO holds its heading; judged over ground, the velocity closest
    # to (1, 0) m/s is the one that turns furthest to port (up-current) within the window
    lim = env.limits
    window = min(lim.max_angular_acceleration * lim.dt, lim.max_angular_velocity) * lim.dt
    assert h_plain.tolist() == pytest.approx([0.0, 0.0], abs=1e-6)
    assert h_aware.tolist() == pytest.approx([window, 0.0], abs=1e-6)
    assert torch.equal(aware.actions(obs)[1], plain.actions(obs)[1])


def test_vo_current_holds_the_line_across_the_current_that_vo_is_carried_off():
    def sail(name):  # (largest distance off the line y = 10, steps to the goal)
        env = make_suite_env([CROSS_CURRENT], traffic_env_options(name, default_env_options()), max_steps=60)
        td = env.rollout(60, traffic_policy(name, env), break_when_any_done=True)
        assert td.get(("next", "success"))[0, -1].item()
        return (td.get(("next", "position"))[0, :, 1] - 10.0).abs().max().item(), td.shape[1]

    (vo_off, vo_steps), (aware_off, aware_steps) = sail("vo"), sail("vo_current")
    # (measured: 0.94 m and 21 steps against 0.39 m and 19)
    assert vo_off > 0.8 and aware_off < 0.5 * vo_off and aware_steps < vo_steps


def test_vessel_capsule_contains_the_swept_disk():
    cap = vessel_capsule(np.array([1.0, 2.0]), np.array([0.5, 0.0]), 4.0, 0.7)
    shape = shapely.Polygon(cap.vertices)
    true = shapely.LineString([(1, 2), (3, 2)]).buffer(0.7, quad_segs=64)
    assert shape.buffer(1e-9).covers(true)  # (tangent to the true arcs, up to rounding)
    assert shape.area == pytest.approx(true.area, rel=0.02)  # 2 * 1.4 + pi * 0.49


def test_track_capsules_leave_out_the_stretch_near_the_goal():
    # a 10 s track along x from the origin at 1 m/s, sampled every 10/24 s; the goal at (5, 0)
    # keeps clear of samples within 0.5 + 0.5: those at x = 4.17 ... 5.83 go, leaving [0, 3.75] and [6.25, 10]
    caps = track_capsules(np.array([0.0, 0.0]), np.array([1.0, 0.0]), 10.0, 0.5, [np.array([5.0, 0.0])], 0.5)
    shapes = [shapely.Polygon(c.vertices) for c in caps]
    assert len(shapes) == 2
    assert [round(s.bounds[0] + 0.5 / math.cos(math.pi / 32), 6) for s in shapes] == [0.0, 6.25]
    assert [round(s.bounds[2] - 0.5 / math.cos(math.pi / 32), 6) for s in shapes] == [3.75, 10.0]
    assert not any(s.covers(shapely.Point(5.0, 0.0)) for s in shapes)


def test_apf_moving_without_vessels_is_the_route_guided_field():
    from usv_torchrl.controllers import MovingPotentialFieldPolicy, PotentialFieldPolicy
    from usv_torchrl.controllers.potential_field import ROUTE_GUIDED_GAINS

    env = make_suite_env([EMPTY], traffic_env_options("apf_moving", default_env_options()))
    td = env.reset()
    moving = MovingPotentialFieldPolicy.from_env(env, **ROUTE_GUIDED_GAINS)
    plain = PotentialFieldPolicy(env.k, env.config.obs_scale, env.limits, **ROUTE_GUIDED_GAINS)
    for _ in range(10):
        obs = td["observation"]
        assert torch.allclose(moving.actions(obs), plain.actions(obs[:, : plain.observation_dim]), atol=1e-6)
        td = env.step(moving(td))["next"]
    assert moving.observation_dim == plain.observation_dim + 7 * 8


def test_replanner_plans_only_for_boats_at_risk_and_starts_over_with_each_episode():
    env = make_suite_env([HEAD_ON, EMPTY], traffic_env_options("path_follower_replan", default_env_options()))
    policy = traffic_policy("path_follower_replan", env)
    td = env.reset()
    for _ in range(6):
        td = env.step(policy(td))["next"]
    # the head-on boat has re-planned (every 3 steps at most), the boat on the empty map never
    assert 1 <= policy.n_replans <= 2 and policy._replanned.tolist() == [True, False]
    td = env.reset()
    policy(td)
    assert policy._replanned.tolist() == [False, False]
