"""benchmarks/unseen_maps.py: the maps nobody tuned on are reproducible, valid scenario files in the paper's frame."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from usv_torchrl.scenario.schema import Scenario

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))  # it imports learner_targets.run_seed
_spec = importlib.util.spec_from_file_location("unseen_maps", ROOT / "benchmarks" / "unseen_maps.py")
unseen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(unseen)


def test_unseen_maps_are_reproducible_scenario_files(tmp_path):
    files = unseen.write_maps(3, unseen.MAP_SEED, tmp_path / "a")
    again = unseen.write_maps(3, unseen.MAP_SEED, tmp_path / "b")
    assert [f.name for f in files] == ["unseen_5151_0.yaml", "unseen_5151_1.yaml", "unseen_5151_2.yaml"]
    for f, g in zip(files, again):
        assert f.read_text() == g.read_text()  # the same seed writes the same maps
        s = Scenario.from_yaml(f)  # valid, and a point can reach the goal (check_path)
        assert s.size == (20.0, 20.0) and s.start == (0.0, 0.0) and s.goal == (19.0, 19.0)
        assert 20 <= len(s.obstacles) <= 40
        assert f.read_text().startswith("# benchmarks/unseen_maps.py: random_scenarios(3, seed=5151)")
    # the first map of the RESULTS.md table (33 obstacles) is the first map written
    assert len(Scenario.from_yaml(files[0]).obstacles) == 33


def test_min_passage_redraws_only_the_map_with_a_narrow_pocket(tmp_path):
    # RESULTS.md: unseen_5151_2's start pocket opens through gaps of 0.39 and 0.49 m only
    plain = unseen.write_maps(3, unseen.MAP_SEED, tmp_path / "a")
    wide = unseen.write_maps(3, unseen.MAP_SEED, tmp_path / "b", min_passage=0.8)
    a, b = ([Scenario.from_yaml(f) for f in fs] for fs in (plain, wide))
    assert a[:2] == b[:2] and a[2] != b[2]
    header = "# benchmarks/unseen_maps.py: random_scenarios(3, seed=5151, min_passage=0.8)"
    assert wide[2].read_text().startswith(header)
