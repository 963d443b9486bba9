"""Bidirectional join, path metrics, clearance and per-step series (pure numpy)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from usv_torchrl.evaluation import (
    JoinedPath,
    bidirectional_path,
    heading_series,
    path_clearance,
    path_metrics,
    turning_angles,
)


def line(xs, y=0.0):
    xs = np.asarray(xs, dtype=float)
    return np.stack([xs, np.full_like(xs, y)], axis=1)


def length(p):
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


# ----------------------------------------------------------------------------------------------
# bidirectional_path
# ----------------------------------------------------------------------------------------------


def test_straight_lines_meet_joined_exact_length():
    goal = (10.0, 0.0)
    fwd = line(range(9))  # 0 .. 8, did not reach
    bwd = line([10.0] + [9.4 - k for k in range(8)])  # 10, 9.4, 8.4, ..., 2.4
    jp = bidirectional_path(fwd, bwd, goal, 1.0, forward_reached=False, backward_reached=False)
    assert isinstance(jp, JoinedPath)
    assert jp.mode == "joined" and jp.success
    # first forward point within 1 m of a backward point: x=2 (0.4 from 2.4)
    assert jp.forward_index == 2
    assert jp.backward_index == 8
    assert jp.meet_distance == pytest.approx(0.4)
    np.testing.assert_allclose(jp.points[:3], fwd[:3])
    np.testing.assert_allclose(jp.points[3:], bwd[::-1])
    np.testing.assert_allclose(jp.points[0], fwd[0])
    np.testing.assert_allclose(jp.points[-1], goal)
    assert jp.length == pytest.approx(10.0, abs=1e-12)


def test_join_takes_nearest_backward_point_not_smallest_index():
    goal = (10.0, 0.0)
    fwd = line(range(6))  # 0 .. 5
    bwd = np.array([[10.0, 0.0], [7.0, 0.0], [5.9, 0.0], [5.2, 0.0], [4.5, 1.5]])
    jp = bidirectional_path(fwd, bwd, goal, 1.0, False, False)
    # forward[4] = (4, 0) is 1.2 from (5.2, 0); forward[5] has j=2 (0.9) and j=3 (0.2) in range
    assert (jp.forward_index, jp.backward_index) == (5, 3)
    np.testing.assert_allclose(jp.points[-4:], bwd[3::-1])
    assert jp.length == pytest.approx(5.0 + 0.2 + 0.7 + 1.1 + 3.0)


def test_join_tie_takes_smallest_backward_index():
    fwd = line([0.0, 1.0])
    bwd = np.array([[3.0, 0.0], [1.0, 0.5], [1.0, -0.5]])  # both 0.5 from forward[1]
    jp = bidirectional_path(fwd, bwd, (3.0, 0.0), 0.6, False, False)
    assert (jp.forward_index, jp.backward_index) == (1, 1)


def test_meet_radius_boundary_is_inclusive():
    goal = (4.0, 0.0)
    fwd = line([0.0, 1.0, 2.0])
    bwd = line([4.0, 3.0])  # forward[2] -> backward[1] is exactly 1.0
    jp = bidirectional_path(fwd, bwd, goal, 1.0, False, False)
    assert jp.mode == "joined"
    assert (jp.forward_index, jp.backward_index) == (2, 1)
    np.testing.assert_allclose(jp.points, line([0, 1, 2, 3, 4]))
    assert jp.meet_distance == 1.0

    jp = bidirectional_path(fwd, bwd, goal, 1.0 - 1e-9, False, False)
    assert jp.mode == "failed" and not jp.success
    np.testing.assert_allclose(jp.points, fwd)
    assert jp.backward_index is None


def test_meet_at_start_when_backward_reached_start():
    goal = (4.0, 0.0)
    bwd = line([4.0, 3.0, 2.0, 1.0, 0.3])  # reached the start (0, 0)
    fwd = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 2.0]])  # went the wrong way
    jp = bidirectional_path(fwd, bwd, goal, 1.0, False, True)
    assert jp.mode == "joined"
    # (0.3, 0) at 0.3 beats (1, 0) at exactly 1.0
    assert (jp.forward_index, jp.backward_index) == (0, 4)
    np.testing.assert_allclose(jp.points, line([0.0, 0.3, 1.0, 2.0, 3.0, 4.0]))
    assert jp.length == pytest.approx(4.0)


def test_coincident_meet_point_is_not_duplicated():
    fwd = line([0.0, 1.0, 2.0])
    bwd = line([4.0, 3.0, 2.0])
    jp = bidirectional_path(fwd, bwd, (4.0, 0.0), 0.5, False, False)
    assert (jp.forward_index, jp.backward_index) == (2, 2)
    np.testing.assert_allclose(jp.points, line([0, 1, 2, 3, 4]))
    assert np.all(np.linalg.norm(np.diff(jp.points, axis=0), axis=1) > 0)


def test_never_meet_forward_reached_appends_goal():
    goal = (10.0, 0.0)
    fwd = line([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9.6])  # stopped 0.4 from the goal
    bwd = np.array([[10.0, 0.0], [10.0, 1.0], [10.0, 2.0]])  # went away
    jp = bidirectional_path(fwd, bwd, goal, 0.3, forward_reached=True, backward_reached=False)
    assert jp.mode == "forward" and jp.success
    assert jp.forward_index == len(fwd) - 1 and jp.backward_index is None
    assert len(jp.points) == len(fwd) + 1
    np.testing.assert_allclose(jp.points[:-1], fwd)
    np.testing.assert_array_equal(jp.points[-1], goal)
    assert jp.length == pytest.approx(10.0)


def test_forward_ending_exactly_at_goal_is_not_duplicated():
    fwd = line([0.0, 1.0, 2.0])
    jp = bidirectional_path(fwd, np.zeros((0, 2)), (2.0, 0.0), 1.0, True, False)
    assert jp.mode == "forward"
    np.testing.assert_allclose(jp.points, fwd)


def test_neither_reached_nor_met_fails():
    fwd = line([0.0, 1.0, 2.0])
    bwd = line([10.0, 9.0, 8.0])
    jp = bidirectional_path(fwd, bwd, (10.0, 0.0), 1.0, False, False)
    assert jp.mode == "failed"
    np.testing.assert_allclose(jp.points, fwd)
    d = jp.to_dict()
    json.dumps(d)
    assert d["success"] is False and d["meet_distance"] is None


def test_backward_reached_but_no_meet_uses_reversed_backward():
    # meet_radius smaller than the 0.4 m the backward boat stopped from the start
    bwd = line([4.0, 3.0, 2.0, 1.0, 0.4])
    fwd = np.array([[0.0, 0.0], [0.0, -1.0]])
    jp = bidirectional_path(fwd, bwd, (4.0, 0.0), 0.2, False, True)
    assert jp.mode == "joined"
    assert (jp.forward_index, jp.backward_index) == (0, 4)
    np.testing.assert_allclose(jp.points, line([0.0, 0.4, 1.0, 2.0, 3.0, 4.0]))


def test_nan_padding_never_meets():
    fwd = np.array([[0.0, 0.0], [1.0, 0.0], [np.nan, np.nan]])
    bwd = np.array([[5.0, 0.0], [np.nan, np.nan]])
    assert bidirectional_path(fwd, bwd, (5.0, 0.0), 1.0, False, False).mode == "failed"


def test_bad_shapes_raise():
    with pytest.raises(ValueError):
        bidirectional_path(np.zeros((3, 3)), np.zeros((2, 2)), (0, 0), 1.0, False, False)
    with pytest.raises(ValueError):
        bidirectional_path(np.zeros((0, 2)), np.zeros((2, 2)), (0, 0), 1.0, False, False)


def test_long_trajectories_chunked():
    # more forward points than one distance-matrix chunk; the meet is in the second chunk
    n = 3000
    fwd = line(np.arange(n) * 0.01)
    bwd = line([40.0, 25.0, 20.005])
    jp = bidirectional_path(fwd, bwd, (40.0, 0.0), 0.006, False, False)
    assert jp.mode == "joined" and jp.forward_index == 2000 and jp.backward_index == 2
    assert jp.length == pytest.approx(40.0)


# ----------------------------------------------------------------------------------------------
# path_metrics
# ----------------------------------------------------------------------------------------------

L_PATH = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [2, 3]], dtype=float)


def test_l_shaped_path_metrics():
    ref = math.hypot(2.0, 3.0)
    m = path_metrics(L_PATH, ref)
    assert m["path_length"] == pytest.approx(5.0)
    assert m["reference_length"] == pytest.approx(ref)
    assert m["path_ratio"] == pytest.approx(5.0 / ref)
    assert m["steps"] == 5
    assert m["mean_forward_distance"] == pytest.approx(1.0)
    assert m["max_heading_change_deg"] == pytest.approx(90.0)
    assert m["mean_heading_change_deg"] == pytest.approx(22.5)  # turns 0, 90, 0, 0
    assert m["total_heading_change_deg"] == pytest.approx(90.0)
    assert "min_clearance" not in m
    json.dumps(m)


def test_zero_length_segments_skipped_in_turns():
    pts = np.insert(L_PATH, 2, L_PATH[2], axis=0)  # the boat stands still once at the corner
    m = path_metrics(pts, 5.0)
    assert m["steps"] == 6
    assert m["path_length"] == pytest.approx(5.0)
    assert m["path_ratio"] == pytest.approx(1.0)
    assert m["mean_forward_distance"] == pytest.approx(5.0 / 6.0)
    assert m["mean_heading_change_deg"] == pytest.approx(22.5)
    assert m["max_heading_change_deg"] == pytest.approx(90.0)


def test_degenerate_paths_and_reference():
    m = path_metrics(np.array([[1.0, 2.0]]), float("inf"))
    assert m["steps"] == 0 and m["path_length"] == 0.0
    assert m["mean_forward_distance"] is None
    assert m["path_ratio"] is None and m["reference_length"] is None
    assert m["mean_heading_change_deg"] == 0.0 and m["max_heading_change_deg"] == 0.0
    json.dumps(m)
    m = path_metrics(line([0.0, 1.0, 2.0]), 0.0)
    assert m["path_ratio"] is None
    assert m["max_heading_change_deg"] == 0.0


def test_turning_angle_wraps():
    a, b = math.radians(170.0), math.radians(-170.0)
    pts = np.array([[0.0, 0.0], [math.cos(a), math.sin(a)]])
    pts = np.vstack([pts, pts[-1] + [math.cos(b), math.sin(b)]])
    (turn,) = turning_angles(pts)
    assert math.degrees(turn) == pytest.approx(20.0)
    assert path_metrics(pts, 1.0)["max_heading_change_deg"] == pytest.approx(20.0)


def circle_clearance(center=(0.0, 0.0), radius=1.0):
    c = np.asarray(center)
    return lambda p: np.linalg.norm(np.asarray(p) - c, axis=1) - radius


def test_min_clearance_segment_closer_than_endpoints():
    pts = np.array([[-2.0, 1.5], [2.03, 1.5]])  # endpoints 1.5 m clear, midpoint 0.5 m
    mc = path_clearance(pts, circle_clearance())
    assert mc == pytest.approx(0.5, abs=1e-3)
    assert mc >= 0.5
    m = path_metrics(pts, 4.0, clearance_fn=circle_clearance())
    assert m["min_clearance"] == pytest.approx(0.5, abs=1e-3)
    assert m["collision_free"] is True
    # the endpoints alone would say 1.5
    assert circle_clearance()(pts).min() == pytest.approx(1.5, abs=0.01)


def test_min_clearance_sampling_spacing_and_crossing():
    pts = np.array([[-3.0, 0.0], [3.0, 0.0]])
    calls = []

    def fn(p):
        calls.append(len(p))
        return circle_clearance()(p)

    m = path_metrics(pts, 6.0, clearance_fn=fn)
    assert m["min_clearance"] == pytest.approx(-1.0)
    assert m["collision_free"] is False
    assert calls == [2 + 119]  # 6 m / 0.05 m = 120 intervals, 119 interior samples
    # a point-only path still works
    assert path_clearance(np.array([[0.0, 3.0]]), circle_clearance()) == pytest.approx(2.0)


def test_min_clearance_without_obstacles_is_none():
    m = path_metrics(L_PATH, 5.0, clearance_fn=lambda p: np.full(len(p), np.inf))
    assert m["min_clearance"] is None
    assert m["collision_free"] is True
    json.dumps(m)


def test_forward_and_boat_heading_metrics():
    fwd = L_PATH[:3]
    m = path_metrics(
        L_PATH, 5.0,
        clearance_fn=circle_clearance((10.0, 10.0), 1.0),
        heading_changes=np.radians([0.0, 10.0, -30.0, 5.0, 0.0]),
        forward_points=fwd,
        forward_heading_changes=np.radians([0.0, 4.0]),
    )
    assert m["boat_max_heading_change_deg"] == pytest.approx(30.0)
    assert m["boat_mean_heading_change_deg"] == pytest.approx(9.0)
    assert m["forward_path_length"] == pytest.approx(2.0)
    assert m["forward_path_ratio"] == pytest.approx(0.4)
    assert m["forward_steps"] == 2
    assert m["forward_max_heading_change_deg"] == 0.0
    assert m["forward_boat_max_heading_change_deg"] == pytest.approx(4.0)
    assert "forward_min_clearance" in m and "forward_reference_length" not in m
    json.dumps(m)


def test_path_metrics_accepts_joined_path():
    jp = bidirectional_path(line([0.0, 1.0, 2.0]), line([4.0, 3.0]), (4.0, 0.0), 1.0, False, False)
    assert path_metrics(jp, 4.0)["path_ratio"] == pytest.approx(1.0)


# ----------------------------------------------------------------------------------------------
# heading_series
# ----------------------------------------------------------------------------------------------


def test_heading_series_l_path():
    s = heading_series(L_PATH)
    np.testing.assert_allclose(s.steering_deg, [0, 0, 90, 0, 0], atol=1e-12)
    np.testing.assert_allclose(s.forward_distance, np.ones(5))
    s = heading_series(L_PATH, initial_heading=math.pi / 2)
    assert s.steering_deg[0] == pytest.approx(-90.0)  # right turn is negative


def test_heading_series_zero_length_step_matches_turning_angles():
    pts = np.array([[0, 0], [1, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    s = heading_series(pts)
    np.testing.assert_allclose(s.steering_deg, [0, 0, 90, 90], atol=1e-12)
    np.testing.assert_allclose(s.forward_distance, [1, 0, 1, 1])
    np.testing.assert_allclose(
        np.abs(s.steering_deg[s.forward_distance > 0][1:]),
        np.degrees(np.abs(turning_angles(pts))),
    )
