"""``USVEnv``: specs, kinematic limits, observation, rewards, termination, resets, determinism, maps."""

from __future__ import annotations

import dataclasses
import math

import pytest
import shapely
import torch
from shapely.geometry import Point
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from usv_torchrl.envs import REWARD_TERMS, USVEnv
from usv_torchrl.envs.gym_env import resolve_scenario
from usv_torchrl.scenario import Circle, Polygon, Rect, Scenario

PAPER = resolve_scenario("paper_20x20")
OPEN = resolve_scenario("open_20x20")
MAP80 = resolve_scenario("map_25x25_80")

DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])


def make_scenario(start, goal, obstacles=(), size=(20.0, 20.0), goal_radius=0.5, safety_radius=0.0):
    return Scenario(size=size, start=start, goal=goal, obstacles=tuple(obstacles), goal_radius=goal_radius,
                    safety_radius=safety_radius)


def step(env: USVEnv, action) -> TensorDict:
    """One ``env.step`` with ``action`` ([2] or [N, 2]); returns the ``next`` tensordict."""
    n = env.batch_size[0]
    a = torch.as_tensor(action, dtype=torch.float32, device=env.device).expand(n, 2).clone()
    return env.step(TensorDict({"action": a}, batch_size=env.batch_size, device=env.device))["next"]


def shapely_geom(o):
    if isinstance(o, Circle):
        return Point(o.center).buffer(o.radius, 1024)
    if isinstance(o, Rect):
        return shapely.box(*o.min, *o.max)
    return shapely.Polygon(o.vertices)


def reference_sd(o, p) -> float:
    if isinstance(o, Circle):
        return math.dist(p, o.center) - o.radius
    g, pt = shapely_geom(o), Point(p)
    return -g.exterior.distance(pt) if g.contains(pt) else pt.distance(g)


def to_world(vec_body, heading):
    """Body-frame vectors ``[..., 2]`` back to the world frame (heading ``[...]``)."""
    c, s = heading.cos(), heading.sin()
    while c.dim() < vec_body.dim() - 1:
        c, s = c.unsqueeze(-1), s.unsqueeze(-1)
    x, y = vec_body[..., 0], vec_body[..., 1]
    return torch.stack((c * x - s * y, s * x + c * y), -1)


# ----------------------------------------------------------------------------------------------
# specs
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("n", [1, 64])
@pytest.mark.parametrize("scenario", [PAPER, OPEN], ids=["paper", "open"])
def test_check_env_specs(device, n, scenario):
    env = USVEnv(scenario, batch_size=[n], device=device)
    check_env_specs(env, seed=0)
    td = env.rollout(30, break_when_any_done=False)
    assert td.batch_size == (n, 30)
    assert td["next", "observation"].shape == (n, 30, 15 + 4 * 5)


@pytest.mark.parametrize("device", DEVICES)
def test_check_env_specs_options(device):
    # Per-boat maps from a pool, every obstacle observed, both directions, a safety radius and a
    # sensor range (absent slots).
    pool = [PAPER, dataclasses.replace(MAP80, safety_radius=0.1), OPEN]
    env = USVEnv(pool, batch_size=[8], device=device, map_sampling="per_reset", k_nearest="all",
                 direction="both", sensor_range=4.0, reward="paper_literal")
    check_env_specs(env, seed=0)
    td = env.rollout(50, break_when_any_done=False)
    assert torch.isfinite(td["next", "observation"]).all()


def test_invalid_options():
    with pytest.raises(ValueError):
        USVEnv(PAPER, batch_size=[2], direction="sideways")
    with pytest.raises(ValueError):
        USVEnv(PAPER, batch_size=[2], k_nearest=-1)
    with pytest.raises(ValueError):
        USVEnv([PAPER, OPEN, MAP80], batch_size=[2])  # 'fixed' needs 1 or N maps
    with pytest.raises(ValueError):
        USVEnv(PAPER, batch_size=[2], min_speed=2.0)
    with pytest.raises(ValueError):
        USVEnv(PAPER, batch_size=[2], reward="dense")


# ----------------------------------------------------------------------------------------------
# kinematics
# ----------------------------------------------------------------------------------------------

LIMIT_CASES = {
    "paper": {},
    # dt 2: the angular velocity limit (20 deg/s * 2 s) exceeds the 30 deg heading change limit.
    "slow_dt2": dict(dt=2.0, min_speed=0.2, max_speed=0.6, max_acceleration=0.1, max_heading_change_deg=30.0),
    "fast_dt_half": dict(dt=0.5, max_speed=2.0, max_acceleration=1.5, max_angular_acceleration_deg=50.0,
                         max_angular_velocity_deg=35.0),
}


def action_sequences(n, t, gen):
    rand = torch.rand(t, n, 2, generator=gen) * 2 - 1
    sign = torch.tensor([1.0, -1.0]).repeat(t // 2 + 1)[:t]
    alt = torch.stack((sign, -sign), -1).unsqueeze(1).expand(t, n, 2)  # (+1, -1), (-1, +1), ...
    full = torch.tensor([1.0, 1.0]).expand(t, n, 2)
    hard = torch.tensor([-1.0, 1.0]).expand(t, n, 2)
    huge = (torch.rand(t, n, 2, generator=gen) * 2 - 1) * 10  # out of the spec: clipped
    bang = torch.where(torch.rand(t, n, 2, generator=gen) < 0.5, -1.0, 1.0)
    return {"random": rand, "alternating": alt, "full_left": full, "full_right": hard, "huge": huge, "bang": bang}


@pytest.mark.parametrize("case", list(LIMIT_CASES))
def test_kinematic_limits_hold(case):
    opts = LIMIT_CASES[case]
    gen = torch.Generator().manual_seed(1)
    t, per = 150, 8
    seqs = action_sequences(per, t, gen)
    names = [name for name in seqs for _ in range(per)]
    actions = torch.cat(list(seqs.values()), dim=1)  # [T, 6 * per, 2]: every sequence at once
    n = actions.shape[1]
    env = USVEnv(MAP80, batch_size=[n], **opts)
    lim = env.limits
    max_dpsi = min(lim.max_heading_change, lim.max_angular_velocity * lim.dt)
    env.set_seed(0)
    it = iter(actions)
    roll = env.rollout(t, policy=lambda td: td.set("action", next(it)), break_when_any_done=False)
    nxt = roll["next"]
    speed, omega = nxt["speed"], nxt["angular_velocity"]
    dpsi, fwd = nxt["heading_change"], nxt["forward_distance"]
    tol = 1e-6
    assert (speed >= lim.min_speed - tol).all() and (speed <= lim.max_speed + tol).all()
    assert (omega.abs() <= lim.max_angular_velocity + tol).all()
    assert (dpsi.abs() <= max_dpsi + tol).all()
    if lim.steerage_speed > 0:  # no way on, no turning
        assert (dpsi.abs() <= max_dpsi * (speed / lim.steerage_speed).clamp(max=1.0) + tol).all()
    assert (fwd >= 0).all() and (fwd <= lim.max_speed * lim.dt + tol).all()
    # The limits are reached (so the bounds above are tight) by the full-rudder sequences.
    reached = dpsi.abs().amax(dim=(1, 2)) >= max_dpsi - 1e-5
    assert all(r for r, name in zip(reached.tolist(), names) if name in ("full_left", "full_right", "bang"))
    assert speed.max() >= lim.max_speed - tol
    # The pose update: the chord of the step, along the mean heading.
    p0, p1 = roll["position"], nxt["position"]
    step_vec = p1 - p0
    torch.testing.assert_close(step_vec.norm(dim=-1, keepdim=True), fwd, rtol=0, atol=2e-5)
    mid = roll["heading"] + dpsi / 2
    expected = fwd * torch.cat((mid.cos(), mid.sin()), -1)
    torch.testing.assert_close(step_vec, expected, rtol=0, atol=2e-5)
    wrapped = torch.remainder(nxt["heading"] - roll["heading"] - dpsi + math.pi, 2 * math.pi) - math.pi
    assert wrapped.abs().max() < 1e-5
    assert (nxt["heading"] >= -math.pi).all() and (nxt["heading"] <= math.pi).all()
    # forward distance = v dt sinc(dpsi / 2)
    sinc = torch.where(dpsi == 0, 1.0, torch.sin(dpsi / 2) / (dpsi / 2))
    full = ~nxt["success"]  # (a step into the goal disk is cut at the entry point)
    torch.testing.assert_close(fwd[full], (speed * lim.dt * sinc)[full], rtol=0, atol=2e-6)
    # Speed and angular velocity change by at most the acceleration limits.
    dv = speed - roll["speed"]
    dw = omega - roll["angular_velocity"]
    assert (dv.abs() <= lim.max_acceleration * lim.dt + tol).all()
    assert (dw.abs() <= lim.max_angular_acceleration * lim.dt + tol).all()


def test_out_of_range_actions_are_clipped():
    a, b = USVEnv(OPEN, batch_size=[1]), USVEnv(OPEN, batch_size=[1])
    a.reset(), b.reset()
    for act in ([7.0, 3.0], [-9.0, -0.5], [0.3, 12.0]):
        clipped = [max(-1.0, min(1.0, x)) for x in act]
        ta, tb = step(a, act), step(b, clipped)
        for k in ("position", "heading", "speed", "angular_velocity", "reward"):
            assert torch.equal(ta[k], tb[k])


def test_full_speed_straight_and_max_turn_hand_values():
    env = USVEnv(make_scenario((1.0, 10.0), (19.0, 10.0)), batch_size=[1])  # heading 0 (east)
    td = env.reset()
    assert td["speed"].item() == 0 and td["angular_velocity"].item() == 0
    nxt = step(env, [0.0, 1.0])
    assert nxt["speed"].item() == pytest.approx(0.8)  # accelerating at 0.8 m/s^2 from rest
    assert nxt["forward_distance"].item() == pytest.approx(0.8)
    nxt = step(env, [0.0, 1.0])
    assert nxt["speed"].item() == 1.0  # clipped at max_speed
    assert nxt["forward_distance"].item() == pytest.approx(1.0, abs=1e-7)  # max_speed * dt
    torch.testing.assert_close(nxt["position"], torch.tensor([[2.8, 10.0]]))
    for _ in range(3):
        nxt = step(env, [0.0, 1.0])
        assert nxt["forward_distance"].item() == pytest.approx(1.0, abs=1e-6)
    torch.testing.assert_close(nxt["position"], torch.tensor([[5.8, 10.0]]))

    # Turning at the limit: 20 deg per step, chord 2 sin(10 deg) / (20 deg in rad) = 0.99493 m.
    chord = 2 * math.sin(math.radians(10)) / math.radians(20)
    assert chord == pytest.approx(0.99493, abs=1e-5)
    env = USVEnv(make_scenario((10.0, 10.0), (19.0, 10.0)), batch_size=[1])
    env.reset()
    n1 = step(env, [1.0, 1.0])  # from rest: v = 0.8, omega = 20 deg/s at once (20 deg/s^2 * 1 s)
    assert n1["angular_velocity"].item() == pytest.approx(math.radians(20))
    assert n1["heading_change"].item() == pytest.approx(math.radians(20))
    assert n1["forward_distance"].item() == pytest.approx(0.8 * chord, abs=1e-6)
    # chord direction: heading + dpsi / 2 = 10 deg
    expected = [10.0 + 0.8 * chord * math.cos(math.radians(10)), 10.0 + 0.8 * chord * math.sin(math.radians(10))]
    torch.testing.assert_close(n1["position"], torch.tensor([expected]))
    n2 = step(env, [1.0, 1.0])
    assert n2["speed"].item() == 1.0
    assert n2["angular_velocity"].item() == pytest.approx(math.radians(20))  # clipped
    assert n2["forward_distance"].item() == pytest.approx(chord, abs=1e-6)
    assert n2["heading"].item() == pytest.approx(math.radians(40))


def test_steerage_speed():
    # At rest the rudder does nothing (the angular velocity still builds up); below the
    # steerage speed the turn scales with the speed; steerage_speed=0 is the bare model.
    env = USVEnv(OPEN, batch_size=[1])
    h0 = env.reset()["heading"].item()
    nxt = step(env, [1.0, -1.0])
    assert nxt["speed"].item() == 0 and nxt["heading_change"].item() == 0 and nxt["heading"].item() == h0
    assert nxt["angular_velocity"].item() == pytest.approx(math.radians(20))
    env.reset()
    nxt = step(env, [1.0, 0.0625])  # v = 0.05 m/s = steerage_speed / 2
    assert nxt["speed"].item() == pytest.approx(0.05)
    assert nxt["heading_change"].item() == pytest.approx(math.radians(10), abs=1e-6)
    env = USVEnv(OPEN, batch_size=[1], steerage_speed=0.0)
    env.reset()
    nxt = step(env, [1.0, -1.0])
    assert nxt["heading_change"].item() == pytest.approx(math.radians(20))
    assert nxt["forward_distance"].item() == 0
    torch.testing.assert_close(nxt["position"], torch.zeros(1, 2))


def test_starts_at_rest_heading_to_goal_and_heading_options():
    env = USVEnv(PAPER, batch_size=[4])
    td = env.reset()
    torch.testing.assert_close(td["position"], torch.zeros(4, 2))
    torch.testing.assert_close(td["heading"], torch.full((4, 1), math.pi / 4))
    assert (td["speed"] == 0).all() and (td["angular_velocity"] == 0).all() and (td["step_count"] == 0).all()
    assert not td["done"].any() and not td["success"].any() and not td["collision"].any()
    obs = td["observation"]
    assert obs[:, 5].tolist() == pytest.approx([1.0] * 4)  # cos(bearing - heading)
    assert obs[:, 6].tolist() == pytest.approx([0.0] * 4, abs=1e-6)

    td = USVEnv(PAPER, batch_size=[3], initial_heading=90).reset()
    torch.testing.assert_close(td["heading"], torch.full((3, 1), math.pi / 2))
    td = USVEnv(PAPER, batch_size=[3], initial_heading=180).reset()  # wrapped to [-pi, pi)
    torch.testing.assert_close(td["heading"], torch.full((3, 1), -math.pi))

    env = USVEnv(PAPER, batch_size=[256], initial_heading=[-30, 60])
    env.set_seed(0)
    h = torch.rad2deg(env.reset()["heading"])
    assert (h >= -30).all() and (h <= 60).all() and h.std() > 10
    env = USVEnv(PAPER, batch_size=[256], initial_heading_noise_deg=5.0)
    h = torch.rad2deg(env.reset()["heading"])
    assert ((h - 45).abs() <= 5 + 1e-4).all() and h.std() > 1

    td = USVEnv(PAPER, batch_size=[2], direction="backward").reset()
    torch.testing.assert_close(td["heading"], torch.full((2, 1), -3 * math.pi / 4))


# ----------------------------------------------------------------------------------------------
# observation
# ----------------------------------------------------------------------------------------------


def test_observation_hand_computed():
    # Boat at (5, 3) heading north (90 deg), goal (15, 13); a circle 2 m ahead and a rect 3 m to starboard.
    sc = make_scenario((5.0, 3.0), (15.0, 13.0), [Circle((5.0, 6.0), 1.0), Rect((8.0, 2.0), (9.0, 4.0))])
    env = USVEnv(sc, batch_size=[1], initial_heading=90, k_nearest=3)
    obs = env.reset()["observation"][0]
    assert obs.shape == (15 + 4 * 3,)
    s2 = math.sqrt(2)
    expected = [
        0.0, 0.0,  # speed, angular velocity
        1.0, -1.0,  # goal offset (10, 10) in the boat frame (x forward = north, y port = west)
        10 * s2 / 10, 1 / s2, -1 / s2,  # distance, cos / sin of the relative bearing
        0.0, 0.5,  # left edge: world (-5, 0)
        0.0, -1.5,  # right edge: world (15, 0)
        -0.3, 0.0,  # bottom edge: world (0, -3)
        1.7, 0.0,  # top edge: world (0, 17)
        0.2, 0.0, 0.2, 1.0,  # circle: nearest point (5, 5), world offset (0, 2)
        0.0, -0.3, 0.3, 1.0,  # rect: nearest point (8, 3), world offset (3, 0)
        0.0, 0.0, 3.0, 0.0,  # no third obstacle: the sentinel (0, 0, padding_clearance / obs_scale, 0)
    ]
    torch.testing.assert_close(obs, torch.tensor(expected), rtol=0, atol=1e-6)
    # After one full step: speed 0.8 of max, omega at its limit.
    obs = step(env, [1.0, 1.0])["observation"][0]
    assert obs[0].item() == pytest.approx(0.8) and obs[1].item() == pytest.approx(1.0)


def observe_at(env: USVEnv, positions, headings):
    """Put the boats at ``positions`` / ``headings`` and observe them (white box)."""
    env._position = torch.as_tensor(positions, dtype=torch.float32)
    env._heading = torch.as_tensor(headings, dtype=torch.float32)
    sd = env._obstacles.signed_distance(env._position)
    return env._observe(sd)


def random_water_points(sc, n, gen):
    pts = []
    geoms = [shapely_geom(o) for o in sc.obstacles]
    while len(pts) < n:
        p = (torch.rand(2, generator=gen) * torch.tensor(sc.size)).tolist()
        if all(not g.contains(Point(p)) for g in geoms):
            pts.append(p)
    return pts


@pytest.mark.parametrize("k", [1, 5, None])
@pytest.mark.parametrize("scenario", [PAPER, MAP80], ids=["paper", "map80"])
def test_k_nearest_against_brute_force(k, scenario):
    gen = torch.Generator().manual_seed(3)
    n = 40
    env = USVEnv(scenario, batch_size=[n], k_nearest=k)
    m = scenario.n_obstacles
    kk = m if k is None else k
    assert env.observation_dim == 15 + 4 * kk
    pts = random_water_points(scenario, n, gen)
    headings = torch.rand(n, generator=gen) * 2 * math.pi - math.pi
    obs, min_clear = observe_at(env, pts, headings)
    block = obs[:, 15:].reshape(n, kk, 4)
    scale = env.config.obs_scale
    for i, p in enumerate(pts):
        ref = sorted((reference_sd(o, p), j) for j, o in enumerate(scenario.obstacles))
        clear = block[i, :, 2] * scale
        torch.testing.assert_close(clear, torch.tensor([d for d, _ in ref[:kk]]), rtol=0, atol=2e-4)
        assert min_clear[i].item() == pytest.approx(ref[0][0], abs=2e-4)
        assert (block[i, :, 3] == 1).all()
        # Each slot's offset points at the surface of an obstacle at that clearance (the right one).
        off_world = to_world(block[i, :, :2] * scale, headings[i])
        for slot in range(kk):
            q = Point(p[0] + off_world[slot, 0].item(), p[1] + off_world[slot, 1].item())
            d = clear[slot].item()
            candidates = [j for dj, j in ref if abs(dj - d) < 1e-3]
            assert any(shapely_geom(scenario.obstacles[j]).exterior.distance(q) < 2e-3 for j in candidates)
            assert math.dist((q.x, q.y), p) == pytest.approx(d, abs=2e-4)


def test_fewer_obstacles_than_k_gives_the_exact_sentinel():
    sc = make_scenario((1.0, 1.0), (19.0, 19.0), [Rect((5.0, 5.0), (6.0, 6.0)), Circle((10.0, 2.0), 0.5)])
    env = USVEnv(sc, batch_size=[3], k_nearest=5, padding_clearance=25.0, obs_scale=5.0)
    env.set_seed(0)
    td = env.rollout(20, break_when_any_done=False)
    block = td["next", "observation"][..., 15:].reshape(3, 20, 5, 4)
    sentinel = torch.tensor([0.0, 0.0, 25.0 / 5.0, 0.0])
    assert (block[..., 2:, :] == sentinel).all()  # exact
    assert (block[..., :2, 3] == 1).all()
    # Open water: every slot is the sentinel and the minimum clearance is +inf.
    env = USVEnv(OPEN, batch_size=[2], k_nearest=3)
    td = env.reset()
    assert (td["observation"][:, 15:].reshape(2, 3, 4) == torch.tensor([0.0, 0.0, 3.0, 0.0])).all()
    assert torch.isinf(td["min_clearance"]).all()
    env = USVEnv(OPEN, batch_size=[2], k_nearest=None)
    assert env.observation_dim == 15
    check_env_specs(env)


def test_sensor_range_marks_far_obstacles_absent():
    env = USVEnv(MAP80, batch_size=[30], k_nearest=6, sensor_range=2.5)
    gen = torch.Generator().manual_seed(5)
    pts = random_water_points(MAP80, 30, gen)
    obs, min_clear = observe_at(env, pts, torch.zeros(30))
    block = obs[:, 15:].reshape(30, 6, 4)
    sentinel = torch.tensor([0.0, 0.0, 3.0, 0.0])
    n_absent = 0
    for i, p in enumerate(pts):
        ref = sorted(reference_sd(o, p) for o in MAP80.obstacles)
        n_in = sum(d <= 2.5 for d in ref)
        valid = block[i, :, 3]
        assert int(valid.sum()) == min(n_in, 6)
        for slot in range(6):
            if slot < n_in:
                assert block[i, slot, 2].item() * 10 == pytest.approx(ref[slot], abs=2e-4)
            else:
                assert torch.equal(block[i, slot], sentinel)
                n_absent += 1
        # The minimum clearance (for the reward) ignores the sensor range.
        assert min_clear[i].item() == pytest.approx(ref[0], abs=2e-4)
    assert n_absent > 0


def test_observation_is_finite_with_safety_radius_and_absent_slots():
    # Regression: with a safety radius, an absent slot (clearance +inf) gave NaN offsets.
    sc = dataclasses.replace(PAPER, safety_radius=0.2)
    env = USVEnv(sc, batch_size=[4], sensor_range=3.0)
    td = env.rollout(40, break_when_any_done=False)
    assert torch.isfinite(td["next", "observation"]).all()
    env = USVEnv([sc, OPEN], batch_size=[2], k_nearest=3)  # padding of the shorter map
    obs = env.reset()["observation"]
    assert torch.isfinite(obs).all()
    assert (obs[1, 15:].reshape(3, 4) == torch.tensor([0.0, 0.0, 3.0, 0.0])).all()


def test_safety_radius_inflates_observed_clearance():
    sc = make_scenario((5.0, 3.0), (15.0, 13.0), [Circle((5.0, 6.0), 1.0)], safety_radius=0.5)
    env = USVEnv(sc, batch_size=[1], initial_heading=90, k_nearest=1)
    td = env.reset()
    assert td["min_clearance"].item() == pytest.approx(1.5)
    torch.testing.assert_close(td["observation"][0, 15:], torch.tensor([0.15, 0.0, 0.15, 1.0]))


# ----------------------------------------------------------------------------------------------
# rewards
# ----------------------------------------------------------------------------------------------


def terms_of(td):
    return {k: td["reward_terms", k].item() for k in REWARD_TERMS}


def test_reward_terms_paper_hand_computed():
    # Heading 60 deg from the goal bearing, one step at 0.8 m/s with no turn.
    sc = make_scenario((0.0, 5.0), (3.0, 5.0), size=(10.0, 10.0))
    env = USVEnv(sc, batch_size=[1], initial_heading=60)
    env.reset()
    nxt = step(env, [0.0, 1.0])
    p1 = (0.8 * math.cos(math.radians(60)), 5.0 + 0.8 * math.sin(math.radians(60)))
    d0, d1 = 3.0, math.dist(p1, (3.0, 5.0))
    theta = math.atan2(5.0 - p1[1], 3.0 - p1[0]) - math.radians(60)
    t = terms_of(nxt)
    assert t["distance"] == pytest.approx(0.99 * 10 * math.exp(-d1) - 10 * math.exp(-d0), abs=1e-5)
    assert t["heading"] == pytest.approx(5 * math.cos(theta) * 0.8, abs=1e-5)
    assert t["step_cost"] == pytest.approx(-0.1)
    assert t["goal"] == 0 and t["collision"] == 0 and t["near_obstacle"] == 0
    assert nxt["reward"].item() == pytest.approx(sum(t.values()), abs=1e-5)

    # paper_literal: 10 exp(-d) and 5 cos(theta), no step cost.
    env = USVEnv(sc, batch_size=[1], initial_heading=60, reward="paper_literal")
    env.reset()
    t = terms_of(step(env, [0.0, 1.0]))
    assert t["distance"] == pytest.approx(10 * math.exp(-d1), abs=1e-5)
    assert t["heading"] == pytest.approx(5 * math.cos(theta), abs=1e-5)
    assert t["step_cost"] == 0 and t["goal"] == 0 and t["collision"] == 0 and t["near_obstacle"] == 0

    # sparse: nothing on an ordinary step.
    env = USVEnv(sc, batch_size=[1], initial_heading=60, reward="sparse")
    env.reset()
    nxt = step(env, [0.0, 1.0])
    assert all(v == 0 for v in terms_of(nxt).values()) and nxt["reward"].item() == 0


@pytest.mark.parametrize("reward", ["paper", "paper_literal", "sparse"])
def test_reward_events_hand_computed(reward):
    goal_w, hit_w = (5.0, -2.0) if reward == "sparse" else (10.0, -5.0)
    # Near an obstacle: clearance 0.1 < 1/6 after the step (rect 0.1 above the track).
    near = make_scenario((1.0, 1.0), (8.0, 1.0), [Rect((1.5, 1.1), (3.0, 2.0))], size=(10.0, 10.0))
    env = USVEnv(near, batch_size=[1], reward=reward)
    env.reset()
    nxt = step(env, [0.0, 1.0])
    t = terms_of(nxt)
    assert nxt["min_clearance"].item() == pytest.approx(0.1, abs=1e-6)
    assert t["near_obstacle"] == (0.0 if reward == "sparse" else -1.0)
    assert not nxt["done"].item()
    # Clearance exactly above the threshold: no penalty.
    far = make_scenario((1.0, 1.0), (8.0, 1.0), [Rect((1.5, 1.2), (3.0, 2.0))], size=(10.0, 10.0))
    env = USVEnv(far, batch_size=[1], reward=reward)
    env.reset()
    assert terms_of(step(env, [0.0, 1.0]))["near_obstacle"] == 0.0

    # Collision: the end point lands in a rect.
    hit = make_scenario((1.0, 1.0), (8.0, 1.0), [Rect((1.5, 0.5), (2.0, 1.5))], size=(10.0, 10.0))
    env = USVEnv(hit, batch_size=[1], reward=reward)
    env.reset()
    nxt = step(env, [0.0, 1.0])
    t = terms_of(nxt)
    assert nxt["collision"].item() and nxt["terminated"].item() and not nxt["success"].item()
    assert t["collision"] == hit_w and t["goal"] == 0
    assert nxt["reward"].item() == pytest.approx(sum(t.values()), abs=1e-6)

    # Goal: the 0.8 m step would end 0.2 m from the goal; the boat stops where it enters the
    # goal disk (radius 0.5), 0.5 m from the goal.
    goal = make_scenario((0.0, 1.0), (1.0, 1.0), size=(10.0, 10.0))
    env = USVEnv(goal, batch_size=[1], reward=reward)
    env.reset()
    nxt = step(env, [0.0, 1.0])
    t = terms_of(nxt)
    assert nxt["success"].item() and nxt["terminated"].item() and not nxt["collision"].item()
    torch.testing.assert_close(nxt["position"], torch.tensor([[0.5, 1.0]]))
    assert t["goal"] == goal_w and t["collision"] == 0
    if reward == "paper":
        assert t["distance"] == pytest.approx(0.99 * 10 * math.exp(-0.5) - 10 * math.exp(-1.0), abs=1e-5)
        assert t["heading"] == pytest.approx(5 * 0.8, abs=1e-5)
    elif reward == "paper_literal":
        assert t["distance"] == pytest.approx(10 * math.exp(-0.5), abs=1e-5)
        assert t["heading"] == pytest.approx(5.0, abs=1e-5)
    assert nxt["reward"].item() == pytest.approx(sum(t.values()), abs=1e-5)


@pytest.mark.parametrize("reward", ["paper", "paper_literal", "sparse"])
def test_reward_is_the_sum_of_its_terms(reward):
    env = USVEnv(PAPER, batch_size=[32], reward=reward, direction="both")
    env.set_seed(0)
    torch.manual_seed(0)
    td = env.rollout(60, break_when_any_done=False)
    nxt = td["next"]
    total = sum(nxt["reward_terms", k] for k in REWARD_TERMS)
    torch.testing.assert_close(nxt["reward"], total, rtol=0, atol=1e-5)
    assert nxt["collision"].any()  # random actions crash sometimes: the events are covered
    if reward == "sparse":
        values = set(nxt["reward"].unique().tolist())
        assert values <= {0.0, 5.0, -2.0}


def episode_returns(reward: str, actions) -> list[float]:
    """Return of one episode per boat for a constant action per boat on open_20x20."""
    n = len(actions)
    env = USVEnv(OPEN, batch_size=[n], reward=reward)
    env.reset()
    a = torch.tensor(actions)
    ret = torch.zeros(n)
    alive = torch.ones(n, dtype=torch.bool)
    for _ in range(env.config.max_steps):
        nxt = step(env, a)
        ret += torch.where(alive, nxt["reward"][:, 0], 0.0)
        alive &= ~nxt["done"][:, 0]
        if not alive.any():
            break
    assert not alive.any()
    return ret.tolist()


@pytest.mark.parametrize("reward", ["paper", "sparse", "paper_literal"])
def test_stalling_does_not_pay_except_literal(reward):
    stall, drive = episode_returns(reward, [[0.0, -1.0], [0.0, 1.0]])
    if reward == "paper_literal":
        # Documents why the default differs: 5 cos(theta) per step for pointing at the goal
        # pays ~1000 for stalling 200 steps against ~160 for driving there.
        assert stall > drive
        assert stall == pytest.approx(200 * 5.0, rel=1e-3)
    else:
        assert stall < drive
    if reward == "paper":
        assert stall == pytest.approx(-0.1 * 200, abs=1e-3)
        assert drive > 100
    if reward == "sparse":
        assert (stall, drive) == (0.0, 5.0)


# ----------------------------------------------------------------------------------------------
# termination
# ----------------------------------------------------------------------------------------------


def test_success_when_the_segment_crosses_the_goal_disk():
    # Steps of 0.8 then 1.0 m: the second segment [0.8, 1.8] passes the goal at 1.5 and would
    # end 0.3 m beyond it, outside the 0.1 m goal radius. The boat stops where it enters the disk.
    sc = make_scenario((0.0, 5.0), (1.5, 5.0), size=(10.0, 10.0), goal_radius=0.1)
    env = USVEnv(sc, batch_size=[1])
    env.reset()
    n1 = step(env, [0.0, 1.0])
    assert not n1["success"].item() and not n1["done"].item()
    n2 = step(env, [0.0, 1.0])
    assert n2["success"].item() and n2["terminated"].item() and n2["done"].item()
    assert not n2["truncated"].item() and not n2["collision"].item()
    torch.testing.assert_close(n2["position"], torch.tensor([[1.4, 5.0]]))
    assert n2["forward_distance"].item() == pytest.approx(0.6, abs=1e-6)
    # A segment passing beside the disk (0.15 m off a 0.1 m radius) is no success.
    sc = make_scenario((0.0, 5.0), (1.5, 5.15), size=(10.0, 10.0), goal_radius=0.1)
    env = USVEnv(sc, batch_size=[1], initial_heading=0)
    env.reset()
    step(env, [0.0, 1.0])
    assert not step(env, [0.0, 1.0])["success"].item()


def test_goal_on_the_edge_of_the_water_is_reached_not_left():
    # The backward search ends at the corner start (0, 0): arriving there is a success even
    # though the full step would leave the water.
    sc = make_scenario((0.0, 0.0), (2.4, 0.0), size=(10.0, 10.0))
    env = USVEnv(sc, batch_size=[1], direction="backward")
    env.reset()
    step(env, [0.0, 1.0])  # 0.8 m, to x = 1.6
    nxt = step(env, [0.0, 1.0])  # 1 m, to x = 0.6: 0.6 from the goal
    assert not nxt["done"].item()
    # The next step would end at x = -0.4, out of the water; it is cut at x = 0.5.
    nxt = step(env, [0.0, 1.0])
    assert nxt["success"].item() and not nxt["collision"].item()
    assert nxt["position"][0, 0].item() == pytest.approx(0.5, abs=1e-6)


def test_collision_obstacle_thin_wall_and_leaving_the_water():
    # Hitting an obstacle through a wall thinner than a step: both ends are in the water.
    wall = make_scenario((0.2, 5.0), (9.0, 5.0), [Rect((0.6, 0.0), (0.65, 7.0))], size=(10.0, 10.0))
    env = USVEnv(wall, batch_size=[1])
    env.reset()
    nxt = step(env, [0.0, 1.0])
    assert nxt["min_clearance"].item() > 0
    assert nxt["collision"].item() and nxt["terminated"].item() and nxt["done"].item()
    # Leaving the water over each of the four edges (0.5 m away, a 0.8 m step).
    for start, heading, axis, beyond in (((0.5, 5.0), 180, 0, lambda v: v < 0), ((9.5, 5.0), 0, 0, lambda v: v > 10),
                                         ((5.0, 0.5), -90, 1, lambda v: v < 0), ((5.0, 9.5), 90, 1, lambda v: v > 10)):
        edge = make_scenario(start, (2.0, 2.0), size=(10.0, 10.0))
        env = USVEnv(edge, batch_size=[1], initial_heading=heading)
        env.reset()
        nxt = step(env, [0.0, 1.0])
        assert beyond(nxt["position"][0, axis].item())
        assert nxt["collision"].item() and nxt["terminated"].item() and not nxt["success"].item(), start
    # Sailing along the edge (on it, not beyond) is allowed.
    env = USVEnv(make_scenario((1.0, 0.0), (9.0, 0.0), size=(10.0, 10.0)), batch_size=[1])
    env.reset()
    assert not step(env, [0.0, 1.0])["done"].item()
    # Reaching the goal and hitting in the same step counts as a collision.
    both = make_scenario((0.0, 5.0), (1.0, 5.0), [Rect((0.4, 4.0), (0.6, 4.95))], size=(10.0, 10.0),
                         goal_radius=0.5)
    env = USVEnv(both, batch_size=[1], initial_heading=-10)
    env.reset()
    nxt = step(env, [0.0, 1.0])
    assert nxt["collision"].item() and not nxt["success"].item()


def test_truncation_at_max_steps_and_done_flags():
    env = USVEnv(OPEN, batch_size=[3], max_steps=5)
    env.reset()
    for t in range(1, 6):
        nxt = step(env, [0.0, -1.0])  # stay put
        assert (nxt["step_count"] == t).all()
        assert not nxt["terminated"].any()
        assert nxt["truncated"].all() == (t == 5)
        assert torch.equal(nxt["done"], nxt["terminated"] | nxt["truncated"])
    # In a rollout: done == terminated | truncated everywhere and episodes restart.
    env = USVEnv(PAPER, batch_size=[16], max_steps=20)
    env.set_seed(0)
    td = env.rollout(50, break_when_any_done=False)
    nxt = td["next"]
    assert torch.equal(nxt["done"], nxt["terminated"] | nxt["truncated"])
    assert not (nxt["terminated"] & nxt["truncated"]).any()
    assert torch.equal(nxt["terminated"], nxt["success"] | nxt["collision"])
    assert (nxt["step_count"] <= 20).all()
    assert torch.equal(nxt["truncated"], (nxt["step_count"] == 20) & ~nxt["terminated"])
    # After a done step the next root state is a fresh start.
    done = nxt["done"][:, :-1, 0]
    assert (td["step_count"][:, 1:, 0][done] == 0).all()
    assert (td["position"][:, 1:][done] == 0).all()


# ----------------------------------------------------------------------------------------------
# resets
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("maps", ["shared", "per_boat"])
def test_partial_reset_touches_only_masked_rows(maps):
    n = 6
    sc = PAPER if maps == "shared" else [PAPER, MAP80, PAPER, MAP80, PAPER, MAP80]
    gen = torch.Generator().manual_seed(0)
    actions = torch.rand(12, n, 2, generator=gen) * 2 - 1
    actions[..., 1] = actions[..., 1].abs()  # keep moving
    env, ref, fresh = (USVEnv(sc, batch_size=[n]) for _ in range(3))
    env.reset(), ref.reset()
    for a in actions[:6]:
        step(env, a), step(ref, a)
    mask = torch.tensor([True, False, True, False, False, True])
    out = env.reset(TensorDict({"_reset": mask.unsqueeze(-1)}, batch_size=[n]))
    f = fresh.reset()
    torch.testing.assert_close(out["observation"][mask], f["observation"][mask], rtol=0, atol=0)
    for k in ("position", "heading", "speed", "angular_velocity", "step_count", "min_clearance"):
        torch.testing.assert_close(out[k][mask], f[k][mask], rtol=0, atol=0)
    # Unmasked rows keep their state: their next steps equal those of an env never reset.
    keep = ~mask
    assert torch.equal(env._position[keep], ref._position[keep])
    assert torch.equal(env._heading[keep], ref._heading[keep])
    assert torch.equal(env._speed[keep], ref._speed[keep])
    assert torch.equal(env._steps[keep], ref._steps[keep])
    n_f = None
    for a in actions[6:]:
        n_e, n_r, n_f = step(env, a), step(ref, a), step(fresh, a)
        for k in ("observation", "position", "heading", "speed", "step_count", "reward", "done"):
            assert torch.equal(n_e[k][keep], n_r[k][keep]), k
            assert torch.equal(n_e[k][mask], n_f[k][mask]), k
    assert (n_f["step_count"][mask] == 6).all() and (n_e["step_count"][keep] == 12).all()


@pytest.mark.parametrize("scenario", [PAPER, [PAPER, MAP80], OPEN], ids=["shared", "per_boat", "open"])
def test_partial_reset_with_an_empty_mask(scenario):
    # Regression: an all-False "_reset" crashed on a shared map (reshape of 0 rows).
    env = USVEnv(scenario, batch_size=[2])
    env.reset()
    before = step(env, [0.0, 1.0])
    env.reset(TensorDict({"_reset": torch.zeros(2, 1, dtype=torch.bool)}, batch_size=[2]))
    assert torch.equal(env._position, before["position"])
    assert (step(env, [0.0, 1.0])["step_count"] == 2).all()


def test_partial_reset_with_a_full_tensordict_keeps_other_rows():
    # The rollout pattern: the previous "next" data plus a "_reset" column.
    n = 4
    env = USVEnv(PAPER, batch_size=[n])
    env.reset()
    for _ in range(3):
        nxt = step(env, [0.0, 1.0])
    mask = torch.tensor([[False], [True], [False], [True]])
    out = env.reset(nxt.clone().set("_reset", mask))
    fresh = USVEnv(PAPER, batch_size=[n]).reset()
    keep = ~mask[:, 0]
    assert torch.equal(out["observation"][keep], nxt["observation"][keep])
    assert torch.equal(out["position"][keep], nxt["position"][keep])
    assert torch.equal(out["observation"][~keep], fresh["observation"][~keep])
    assert (out["step_count"][~keep] == 0).all() and (out["step_count"][keep] == 3).all()


def test_direction_both_and_backward():
    env = USVEnv(PAPER, batch_size=[4], direction="both")
    td = env.reset()
    assert td["direction"][:, 0].tolist() == [0, 1, 0, 1]
    torch.testing.assert_close(td["position"], torch.tensor([[0.0, 0.0], [19.0, 19.0]] * 2))
    torch.testing.assert_close(td["heading"][:, 0], torch.tensor([math.pi / 4, -3 * math.pi / 4] * 2))
    # The goal offset (in the boat frame) points to the other end for each boat.
    goal_world = td["position"] + to_world(td["observation"][:, 2:4] * 10, td["heading"][:, 0])
    torch.testing.assert_close(goal_world, torch.tensor([[19.0, 19.0], [0.0, 0.0]] * 2), rtol=0, atol=1e-5)
    env = USVEnv(PAPER, batch_size=[2], direction="backward")
    td = env.reset()
    assert td["direction"][:, 0].tolist() == [1, 1]
    torch.testing.assert_close(td["position"], torch.full((2, 2), 19.0))
    # A backward boat reaching the start is a success.
    sc = make_scenario((1.0, 5.0), (0.0, 5.0), size=(10.0, 10.0))
    env = USVEnv(sc, batch_size=[1], direction="backward")
    env.reset()
    assert step(env, [0.0, 1.0])["success"].item()


# ----------------------------------------------------------------------------------------------
# determinism
# ----------------------------------------------------------------------------------------------


def scripted_rollout(env, seed, actions):
    env.set_seed(seed)
    it = iter(actions)
    return env.rollout(len(actions), policy=lambda td: td.set("action", next(it)), break_when_any_done=False)


@pytest.mark.parametrize("opts", [{}, {"initial_heading": [-180, 180], "direction": "both"},
                                  {"initial_heading_noise_deg": 30.0, "k_nearest": None}])
def test_same_seed_same_rollout(opts):
    gen = torch.Generator().manual_seed(7)
    actions = torch.rand(60, 16, 2, generator=gen) * 2 - 1
    a = scripted_rollout(USVEnv(PAPER, batch_size=[16], max_steps=20, **opts), 11, actions)
    b = scripted_rollout(USVEnv(PAPER, batch_size=[16], max_steps=20, **opts), 11, actions)
    assert a["next", "done"].sum() > 16  # several resets happened
    assert (a == b).all()
    if "initial_heading" in opts or "initial_heading_noise_deg" in opts:
        c = scripted_rollout(USVEnv(PAPER, batch_size=[16], max_steps=20, **opts), 12, actions)
        assert not torch.equal(a["heading"][:, 0], c["heading"][:, 0])


# ----------------------------------------------------------------------------------------------
# several maps
# ----------------------------------------------------------------------------------------------

POOL = [
    make_scenario((0.0, 0.0), (19.0, 19.0), [Rect((4.0, 4.0), (6.0, 6.0))]),
    make_scenario((1.0, 18.0), (18.0, 1.0), [Circle((9.0, 9.0), 2.0), Rect((2.0, 12.0), (3.0, 15.0))]),
    make_scenario((10.0, 0.5), (10.0, 19.0), [Polygon(((8.0, 5.0), (12.0, 5.0), (10.0, 8.0)))]),
]


def identify_maps(td):
    """Index into POOL of each boat's map, from its start position and the goal in its observation."""
    goal_world = td["position"] + to_world(td["observation"][:, 2:4] * 10, td["heading"][:, 0])
    out = []
    for g in goal_world.tolist():
        (j,) = [j for j, s in enumerate(POOL) if math.dist(g, s.goal) < 1e-3]
        out.append(j)
    return out


def test_fixed_map_per_boat():
    env = USVEnv(POOL, batch_size=[3], k_nearest=2)
    td = env.reset()
    assert identify_maps(td) == [0, 1, 2]
    for i, sc in enumerate(POOL):
        assert td["position"][i].tolist() == list(sc.start)
        ref = min(reference_sd(o, sc.start) for o in sc.obstacles)
        assert td["min_clearance"][i].item() == pytest.approx(ref, abs=1e-4)
    # The maps stay with their boats through resets.
    td = env.rollout(60, break_when_any_done=False)
    assert identify_maps(td[:, -1]) == [0, 1, 2]


def test_per_reset_map_sampling():
    n = 24
    env = USVEnv(POOL, batch_size=[n], map_sampling="per_reset", k_nearest=2)
    env.set_seed(0)
    draws = []
    for _ in range(3):
        td = env.reset()
        maps = identify_maps(td)
        draws.append(maps)
        for i, j in enumerate(maps):
            sc = POOL[j]
            assert td["position"][i].tolist() == list(sc.start)
            ref = min(reference_sd(o, sc.start) for o in sc.obstacles)
            assert td["min_clearance"][i].item() == pytest.approx(ref, abs=1e-4)
    assert all(set(d) == {0, 1, 2} for d in draws)  # every map is drawn
    assert draws[0] != draws[1] != draws[2]  # and redrawn on reset

    # A partial reset redraws only the masked boats; the others keep map and state.
    before = identify_maps(td)
    nxt = step(env, [0.0, 1.0])
    mask = torch.zeros(n, dtype=torch.bool)
    mask[::2] = True
    out = env.reset(TensorDict({"_reset": mask.unsqueeze(-1)}, batch_size=[n]))
    after_step = step(env, [0.0, -1.0])  # brake to a stop: no movement needed to read the maps
    after = identify_maps(after_step)
    assert [a for a, m in zip(after, mask) if not m] == [b for b, m in zip(before, mask) if not m]
    assert [a for a, m in zip(after, mask) if m] != [b for b, m in zip(before, mask) if m]
    assert (out["step_count"][mask] == 0).all()
    keep = ~mask
    torch.testing.assert_close(after_step["min_clearance"][keep], nxt["min_clearance"][keep], rtol=0, atol=1e-6)
    for i in mask.nonzero()[:, 0].tolist():
        sc = POOL[after[i]]
        assert out["position"][i].tolist() == list(sc.start)
