"""Which plan a greedy evaluation reports: the shortest collision-free one, and it says which."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_torchrl.evaluation.greedy import best_plan
from usv_torchrl.evaluation.paths import JoinedPath

START, GOAL = np.array([0.0, 0.0]), np.array([10.0, 0.0])
JOINED = JoinedPath(np.array([[0.0, 0.0], [0.0, 5.0], [10.0, 5.0], [10.0, 0.0]]), "joined", 1, 1, 0.0)  # 20 m
FORWARD = JoinedPath(np.array([[0.0, 0.0], [5.0, 1.0], [10.0, 0.0]]), "forward", 1, None)  # 2 sqrt(26) m
BACKWARD = JoinedPath(np.array([[0.0, 0.0], [10.0, 0.0]]), "backward", 0, 1, 0.0)  # 10 m, straight
DPSI = np.zeros(2)


def open_water(points: np.ndarray) -> np.ndarray:
    return np.full(len(points), np.inf)


def buoy(points: np.ndarray) -> np.ndarray:
    """A circle of radius 0.5 m at (5, 0): the straight line crosses it, the others pass clear."""
    return np.linalg.norm(np.asarray(points) - [5.0, 0.0], axis=1) - 0.5


def test_the_shortest_plan_is_reported_and_named():
    plan, metrics = best_plan([JOINED, FORWARD, BACKWARD], 10.0, open_water, FORWARD.points, DPSI)
    assert plan.mode == "backward"
    assert metrics["path_length"] == pytest.approx(10.0) and metrics["path_ratio"] == pytest.approx(1.0)
    # the forward boat's own figures stay those of the forward trajectory
    assert metrics["forward_path_length"] == pytest.approx(2 * math.sqrt(26.0))


def test_a_plan_that_crosses_an_obstacle_never_wins():
    plan, metrics = best_plan([JOINED, FORWARD, BACKWARD], 10.0, buoy, FORWARD.points, DPSI)
    assert plan.mode == "forward"  # the straight backward line is shorter but crosses the buoy
    assert metrics["path_length"] == pytest.approx(2 * math.sqrt(26.0))
    assert metrics["min_clearance"] == pytest.approx(5 / math.sqrt(26.0) - 0.5, abs=1e-3)


def test_the_join_is_kept_when_it_is_shorter_than_the_boat_alone():
    long_way = JoinedPath(np.array([[0.0, 0.0], [0.0, 20.0], [10.0, 20.0], [10.0, 0.0]]), "forward", 3, None)
    plan, metrics = best_plan([JOINED, long_way], 10.0, open_water, long_way.points, np.zeros(3))
    assert plan.mode == "joined" and metrics["path_length"] == pytest.approx(20.0)


def test_no_clear_plan_is_a_failure_that_says_why():
    straight_join = JoinedPath(BACKWARD.points, "joined", 0, 1, 0.0)
    plan, metrics = best_plan([straight_join], 10.0, buoy, FORWARD.points, DPSI)
    assert plan.mode == "failed" and not plan.success
    assert metrics["failure"] == "joined path crosses an obstacle"
