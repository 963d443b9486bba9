"""The run log (episodes.csv, evals.csv) and the loop's counters and schedule, by hand."""

from __future__ import annotations

import math

import pytest

from usv_torchrl.training.run_log import (
    EPISODE_CLOCK_FIELDS,
    EPISODE_OUTCOME_FIELDS,
    EVAL_FIELDS,
    RunLog,
    episode_fields,
    read_rows,
    write_rows,
)
from usv_torchrl.training.schedule import Counters, Schedule


def test_episode_columns_follow_the_reward_terms():
    assert episode_fields(("goal", "hit")) == EPISODE_OUTCOME_FIELDS + ("term_goal", "term_hit") + EPISODE_CLOCK_FIELDS
    assert EVAL_FIELDS[:4] == ("episode", "frames", "updates", "wall_time")


def _episode(n: int, frames: int) -> dict:
    return {"episode": n, "phase": "train", "direction": "forward", "return": 1.5, "steps": 3, "success": True,
            "collision": False, "term_goal": 10.0, "frames": frames, "updates": 0, "wall_time": 0.1,
            "not_a_column": "dropped"}


def test_run_log_round_trip_and_cut_back(tmp_path):
    log = RunLog(tmp_path, ("goal",))
    assert not RunLog.holds_run(tmp_path)
    log.add_episodes([])  # nothing finished: no file, no header
    assert not log.episodes_path.exists()
    log.add_episodes([_episode(0, 64), _episode(1, 64)])
    log.add_episodes([_episode(2, 128)])
    log.add_evaluation({"episode": 2, "frames": 64, "updates": 5, "wall_time": 1.0, "success": False})
    log.add_evaluation({"episode": 3, "frames": 128, "updates": 9, "wall_time": 2.0, "success": True})
    assert RunLog.holds_run(tmp_path)
    header = log.episodes_path.read_text().splitlines()[0]
    assert header == ",".join(episode_fields(("goal",)))
    rows = log.episodes()
    assert [r["episode"] for r in rows] == ["0", "1", "2"] and rows[0]["success"] == "True"
    assert "not_a_column" not in rows[0]
    assert log.evaluations()[1]["mode"] == ""  # a metric the row did not have is an empty cell
    assert log.evaluated_at(128) and not log.evaluated_at(64)

    # A checkpoint taken after 2 episodes and 64 frames: later rows are the lost segment's.
    log.cut_back(episodes=2, frames=64)
    assert [r["episode"] for r in log.episodes()] == ["0", "1"]
    assert [r["frames"] for r in log.evaluations()] == ["64"]
    assert log.episodes_path.read_text().splitlines()[0] == header
    log.cut_back(episodes=0, frames=0)
    assert log.episodes() == [] and log.evaluations() == []
    assert log.episodes_path.read_text().splitlines() == [header]  # the header stays: no second one later
    log.add_episodes([_episode(0, 64)])
    assert [r["episode"] for r in log.episodes()] == ["0"]


def test_a_row_torn_by_a_kill_is_not_read(tmp_path):
    path = tmp_path / "episodes.csv"
    write_rows(path, ["episode", "frames"], [{"episode": 0, "frames": 64}])
    with path.open("a") as f:
        f.write("1,1")  # the kill came in the middle of the next row
    assert read_rows(path) == [{"episode": "0", "frames": "64"}]


def test_write_rows_replaces_the_file(tmp_path):
    path = tmp_path / "sub" / "x.csv"
    write_rows(path, ["a", "b"], [{"a": 1, "b": None}])
    write_rows(path, ["a", "b"], [{"a": 2, "b": 3}])
    assert read_rows(path) == [{"a": "2", "b": "3"}]
    assert read_rows(tmp_path / "missing.csv") == []


def test_counters_number_episodes_by_phase_and_round_trip():
    c = Counters(frames=64, updates=7)
    warm, train = [{"return": 0.0}], [{"return": 1.0}, {"return": 2.0}]
    c.record_episodes(warm, learning=False)
    c.record_episodes(train, learning=True)
    assert [r["episode"] for r in warm + train] == [0, 1, 2]
    assert [r["phase"] for r in warm + train] == ["warmup", "train", "train"]
    assert train[1]["frames"] == 64 and train[1]["updates"] == 7
    assert (c.episodes, c.warmup_episodes, c.train_episodes) == (3, 1, 2)
    other = Counters()
    other.load_state_dict(c.state_dict() | {"next_eval": 50})  # a checkpoint's dict also holds the schedule's
    assert other.state_dict() == c.state_dict()


def _schedule(**kw) -> Schedule:
    base = dict(episodes=20, frame_budget=math.inf, warmup_frames=64, updates_per_frame=0.3, eval_interval=5,
                checkpoint_interval=10, next_eval=5, next_checkpoint=10)
    return Schedule(**(base | kw))


def test_update_debt_carries_fractions_and_survives_an_interrupted_update():
    s = _schedule()
    # 0.3 updates per frame, 8 frames a batch: 2.4 -> 2 updates (0.4 left), 2.8 -> 2, 3.2 -> 3.
    assert [sum(1 for _ in s.due_updates(8)) for _ in range(3)] == [2, 2, 3]
    s = _schedule(updates_per_frame=1.0)
    for _ in s.due_updates(4):
        break  # interrupted inside the first update: it was not paid for
    assert s.update_debt == 4.0


def test_a_negative_update_rate_is_refused_naming_the_field():
    from usv_torchrl.errors import ConfigError
    from usv_torchrl.training.factories import load_config

    with pytest.raises(ConfigError, match=r"^algo\.updates_per_frame must be >= 0 .*got -0\.5$"):
        Schedule.from_config(load_config(overrides=["algo.updates_per_frame=-0.5"]))


def test_running_learning_and_due_points():
    s, c = _schedule(frame_budget=100), Counters()
    assert s.running(c) and not s.learning(c)
    c.frames = 64
    assert s.learning(c)
    c.frames = 100
    assert not s.running(c)  # the frame budget is spent
    c.frames, c.train_episodes = 0, 4
    assert not s.evaluation_due(c)
    c.train_episodes = 7
    assert s.evaluation_due(c) and s.next_eval == 10 and not s.evaluation_due(c)
    assert not s.checkpoint_due(c)
    c.train_episodes = 20
    assert s.checkpoint_due(c) and s.next_checkpoint == 20
    assert not s.running(c) and s.progress(c) == 1.0
    restored = _schedule()
    restored.load_state_dict(s.state_dict())
    assert restored.state_dict() == s.state_dict()


def test_curriculum_widens_with_the_run():
    assert _schedule().map_pool_limit(Counters()) is None  # a fixed map
    assert _schedule(pool_size=100).map_pool_limit(Counters()) is None  # start_fraction 1: no curriculum
    s = _schedule(pool_size=100, curriculum_start=0.5, curriculum_ramp=0.5)
    assert s.map_pool_limit(Counters()) == 50
    assert s.map_pool_limit(Counters(train_episodes=5)) == 75  # progress 0.25: half the ramp
    assert s.map_pool_limit(Counters(train_episodes=10)) == 100
    with pytest.raises(ValueError, match="curriculum.start_fraction"):
        _schedule(pool_size=100, curriculum_start=0.0).map_pool_limit(Counters())


def test_a_config_saved_before_direction_left_the_schema_resumes_as_it_ran():
    from omegaconf import OmegaConf

    from usv_torchrl.training.run import _current_layout

    old = OmegaConf.create({"algo": {"gamma": 0.9}, "env": {"direction": "forward", "shaping_gamma": 0.99}})
    new = _current_layout(old)
    assert "direction" not in new.env and new.env.shaping_gamma == 0.9  # what the envs were built with
    current = OmegaConf.create({"algo": {"gamma": 0.9}, "env": {"shaping_gamma": 0.5}})
    assert _current_layout(current).env.shaping_gamma == 0.5  # a current config is left as it is


def test_best_evaluation_ranks_the_forward_boat_alone_then_its_path():
    from usv_torchrl.training.schedule import BestEvaluation

    score = BestEvaluation.score_of
    assert score({"forward_outcome": "timeout", "forward_path_ratio": None}) == (0.0, -math.inf)
    assert score({"forward_outcome": "success", "forward_path_ratio": 1.05}) == (1.0, -1.05)
    assert score({"success_rate": 0.9, "median_path_ratio": 1.1}) == (0.9, -1.1)
    best, c = BestEvaluation(), Counters(frames=100, train_episodes=10)
    assert best.offer({"forward_outcome": "collision"}, c)  # the first evaluation is the best so far
    c.frames, c.train_episodes = 200, 20
    assert best.offer({"forward_outcome": "success", "forward_path_ratio": 1.2}, c)
    c.frames = 300
    assert not best.offer({"forward_outcome": "success", "forward_path_ratio": 1.2}, c)  # a tie keeps the first
    assert not best.offer({"forward_outcome": "timeout"}, c)
    c.frames = 400
    assert best.offer({"forward_outcome": "success", "forward_path_ratio": 1.1}, c)
    assert (best.frames, best.score) == (400, (1.0, -1.1))
    again = BestEvaluation()
    again.load_state_dict(best.state_dict())
    assert again == best
    again.load_state_dict(None)  # a checkpoint from before best.pt existed
    assert again.score is None
