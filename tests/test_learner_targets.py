"""benchmarks/learner_targets.py: the worst-window row counts a direction without a window as missed."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("learner_targets", ROOT / "benchmarks" / "learner_targets.py")
learner_targets = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(learner_targets)

ROW = "worst 100-episode success after solved, both directions (>= 0.70)"


def _eval(worst_f, worst_b, last_b=0.95):
    return {"forward_outcome": "success", "forward_path_ratio": 1.02, "path_ratio": 1.02, "wall_time": 60.0,
            "convergence": {"forward_solved_episode": 200, "worst100_success_forward": worst_f,
                            "worst100_success_backward": worst_b, "last100_success_forward": 0.99,
                            "last100_success_backward": last_b}}


def _row(evals):
    (values, summary, met), = [(v, s, m) for name, v, s, m in learner_targets.targets(evals) if name == ROW]
    return values, summary, met


def test_the_worse_direction_decides_each_seed():
    values, summary, met = _row([_eval(0.9, 0.75), _eval(0.72, 0.8)])
    assert values == [0.75, 0.72] and summary == "min 0.72" and met
    assert _row([_eval(0.9, 0.75), _eval(0.95, 0.69)])[2] is False


def test_a_backward_boat_without_a_window_after_the_solved_point_is_a_miss():
    # seed 2 of RESULTS.md's collision_penalty=-20 trial: the forward window 1.00, the backward boat
    # with fewer than 100 episodes after the solved point
    values, summary, met = _row([_eval(0.9, 0.8), _eval(1.0, None)])
    assert values == [0.8, None] and summary == "min 0.80" and not met


def test_one_collector_has_only_the_forward_window():
    values, _, met = _row([_eval(0.9, None, last_b=None), _eval(0.8, None, last_b=None)])
    assert values == [0.9, 0.8] and met


def test_the_final_action_error_is_the_mean_of_the_last_ten_logged_values(tmp_path):
    log = tmp_path / "logs" / "scalars" / "train"
    log.mkdir(parents=True)
    # 12 logged values 1..12 (step, value): the last 10 are 3..12, mean 7.5
    (log / "bc_error.csv").write_text("".join(f"{256 * i},{float(i)}\n" for i in range(1, 13)))
    assert learner_targets.final_action_error(tmp_path) == 7.5
    assert learner_targets.final_action_error(tmp_path / "no_labels") is None
