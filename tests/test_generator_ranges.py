"""The generators' (lo, hi) arguments: one check, one wording, nothing rounded."""

import pytest

from usv_torchrl.resources import conf_dir
from usv_torchrl.scenario.currents import random_current
from usv_torchrl.scenario.generator import random_scenario
from usv_torchrl.scenario.ranges import count_range, number_range
from usv_torchrl.scenario.schema import Scenario
from usv_torchrl.scenario.traffic import random_traffic

OPEN = Scenario.from_yaml(conf_dir() / "scenario" / "open_20x20.yaml")


def test_number_range_bounds():
    assert number_range((0.0, 1.0), "x", 0.0, 1.0) == (0.0, 1.0)
    assert number_range([2, 3], "x", 0.0) == (2.0, 3.0)
    with pytest.raises(ValueError, match=r"^x must satisfy 0 < lo <= hi, got \(0.0, 1.0\)$"):
        number_range((0.0, 1.0), "x", 0.0, lo_strict=True)
    with pytest.raises(ValueError, match=r"^x must satisfy 0 <= lo <= hi <= 1, got \(0.5, 1.5\)$"):
        number_range((0.5, 1.5), "x", 0.0, 1.0)
    with pytest.raises(ValueError, match=r"^x must satisfy 0.01 <= lo <= hi, got \(2, 1\)$"):
        number_range((2, 1), "x", 0.01)
    for bad in ((1.0,), (1.0, float("nan")), "ab", (True, 2.0), 3.0):
        with pytest.raises(ValueError, match=r"^x must be a \(lo, hi\) pair of numbers, got "):
            number_range(bad, "x", 0.0)


def test_count_range_refuses_what_it_would_have_to_round():
    assert count_range(3, "n", 0) == (3, 3)
    assert count_range((2, 8), "n", 0) == (2, 8)
    for bad in ((2.5, 4), 2.0, (1, 2, 3), True):
        with pytest.raises(ValueError, match=r"^n must be an int or a \(lo, hi\) pair of ints, got "):
            count_range(bad, "n", 0)
    with pytest.raises(ValueError, match=r"^n must satisfy 1 <= lo <= hi, got \(0, 2\)$"):
        count_range((0, 2), "n", 1)


def test_each_generator_names_its_argument():
    # a float count was truncated before (n_obstacles=(2.5, 4) drew 2-4 obstacles): now refused
    with pytest.raises(ValueError, match=r"^n_obstacles must be an int or a \(lo, hi\) pair of ints, got \(2.5, 4\)$"):
        random_scenario(0, n_obstacles=(2.5, 4))
    with pytest.raises(ValueError, match=r"^radius_range must satisfy 0.01 <= lo <= hi, got \(0.0, 1.0\)$"):
        random_scenario(0, radius_range=(0.0, 1.0))
    with pytest.raises(ValueError, match=r"^n_vessels must be an int or a \(lo, hi\) pair of ints, got \(1.5, 3\)$"):
        random_traffic(OPEN, 0, n_vessels=(1.5, 3))
    with pytest.raises(ValueError, match=r"^n_vessels must satisfy 0 <= lo <= hi, got -1$"):
        random_traffic(OPEN, 0, n_vessels=-1)
    with pytest.raises(ValueError, match=r"^meet_fraction must satisfy 0 < lo <= hi, got \(0.0, 0.5\)$"):
        random_traffic(OPEN, 0, meet_fraction=(0.0, 0.5))
    with pytest.raises(ValueError, match=r"^along must satisfy 0 <= lo <= hi <= 1, got \(0.2, 1.2\)$"):
        random_current(OPEN, 0, along=(0.2, 1.2))
