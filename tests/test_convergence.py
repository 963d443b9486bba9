"""Convergence metrics on synthetic return curves and logs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from usv_torchrl.evaluation import (
    convergence_episode,
    convergence_report,
    final_level,
    moving_average,
    read_episode_csv,
    solved_episode,
    write_episode_csv,
)

N = 1000
K = np.arange(N)


def test_moving_average_trailing():
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    np.testing.assert_allclose(moving_average(x, 2), [1.0, 1.5, 2.5, 3.5, 4.5])
    np.testing.assert_allclose(moving_average(x, 3), [1.0, 1.5, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(moving_average(x, 10), [1.0, 1.5, 2.0, 2.5, 3.0])
    np.testing.assert_allclose(moving_average(x, 1), x)
    assert moving_average([], 5).shape == (0,)
    with pytest.raises(ValueError):
        moving_average(x, 0)


def test_final_level_last_ten_percent():
    r = np.arange(100, dtype=float)
    assert final_level(r) == pytest.approx(np.mean(r[-10:]))
    assert final_level(r[:15]) == pytest.approx(np.mean(r[13:15]))  # ceil(1.5) = 2
    assert final_level([7.0]) == 7.0


def test_step_function_converges_at_known_episode():
    r = np.where(K < 200, 0.0, 100.0)
    # final 100, band 5; ma[k] = 100 (k - 199) / 50 >= 95  <=>  k >= 246.5
    assert convergence_episode(r, window=50) == 247
    # a wider window moves it accordingly: 100 (k - 199) / 100 >= 95  <=>  k >= 294
    assert convergence_episode(r, window=100) == 294
    # a looser tolerance moves it earlier: >= 90  <=>  k >= 244
    assert convergence_episode(r, window=50, tolerance=0.10) == 244


def test_noisy_ramp_within_a_window_of_the_clean_answer():
    clean = np.minimum(K / 300.0, 1.0) * 100.0
    k_clean = convergence_episode(clean)
    assert k_clean == 311  # ma >= 95 once the 50-window average of the ramp tail passes 95
    for seed in range(3):
        noisy = clean + np.random.default_rng(seed).normal(0.0, 5.0, N)
        k = convergence_episode(noisy)
        assert k is not None and abs(k - k_clean) <= 50


def test_curve_still_moving_at_the_end_never_converges():
    assert convergence_episode((K / N) ** 8 * 100.0) is None
    r = np.full(N, 100.0)
    r[-5:] = -1000.0  # collapse at the very end
    assert convergence_episode(r) is None


def test_too_few_episodes():
    assert convergence_episode(np.ones(49), window=50) is None
    assert convergence_episode(np.ones(50), window=50) == 0
    assert convergence_episode(np.zeros(0)) is None


def test_constant_curves_converged_from_the_start():
    assert convergence_episode(np.zeros(N)) == 0
    assert convergence_episode(np.full(N, 3.3)) == 0
    assert convergence_episode(np.full(N, -1e6)) == 0


def test_final_level_near_zero():
    r = np.where(K < 300, -200.0, 0.0) + np.random.default_rng(0).normal(0.0, 1.0, N)
    # default: 5 % of the curve's travel (200 -> band 10): ma >= -10 from k = 347 on
    k = convergence_episode(r)
    assert k is not None and abs(k - 347) <= 3
    assert convergence_episode(r, scale="range") == k
    # the literal 5 %-of-final band has ~zero width here: noise decides, never settles
    assert convergence_episode(r, scale="final") is None
    # the same curve shifted by an offset large enough to dominate: 5 % of |final| wins
    shifted = r + 10_000.0
    assert convergence_episode(shifted) == 0  # band 500 > the whole curve's travel


def test_final_scale_is_the_literal_rule_when_final_dominates():
    r = np.where(K < 200, 900.0, 1000.0)  # travel 100, final 1000: band 50 in "max" and "final"
    # ma >= 950  <=>  900 + 100 (k - 199) / 50 >= 950  <=>  k >= 224
    assert convergence_episode(r) == convergence_episode(r, scale="final") == 224
    # settling-time band (5 % of the 100 travel): ma >= 995  <=>  k >= 246.5
    assert convergence_episode(r, scale="range") == 247


def test_bad_arguments():
    with pytest.raises(ValueError):
        convergence_episode(np.ones(100), scale="nope")
    with pytest.raises(ValueError):
        convergence_episode(np.array([1.0] * 60 + [np.nan]))


# ----------------------------------------------------------------------------------------------
# solved_episode
# ----------------------------------------------------------------------------------------------


def test_solved_episode_cases():
    ep = np.array([10, 20, 30, 40, 50])
    assert solved_episode(ep, [True] * 5) == 10
    assert solved_episode(ep, [False, True, False, True, True]) == 40
    assert solved_episode(ep, [True, True, True, True, False]) is None
    assert solved_episode(ep, [False] * 4 + [True]) == 50
    assert solved_episode([], []) is None
    # unsorted input is ordered by episode
    assert solved_episode([30, 10, 20], [True, False, True]) == 20
    # CSV strings
    assert solved_episode([1, 2, 3], ["True", "False", "True"]) == 3
    with pytest.raises(ValueError):
        solved_episode([1, 2], [True])


# ----------------------------------------------------------------------------------------------
# report and CSV
# ----------------------------------------------------------------------------------------------


def make_log(n_warm=20, n_train=600, step_at=200):
    rows = []
    frames, t = 0, 0.0
    for e in range(n_warm + n_train):
        phase = "warmup" if e < n_warm else "train"
        k = e - n_warm
        ret = -50.0 if phase == "warmup" else (0.0 if k < step_at else 100.0)
        frames += 100
        t += 0.5
        rows.append(
            dict(episode=e, direction=e % 2, **{"return": ret}, steps=100,
                 success=ret > 50, collision=ret < 50, frames=frames, wall_time=t, phase=phase)
        )
    return rows


def test_convergence_report_counts_from_first_update():
    rows = make_log()
    evals = [
        dict(episode=100, success=False, frames=12_000, wall_time=60.0),
        dict(episode=250, success=True, frames=27_000, wall_time=135.0),
        dict(episode=300, success=False, frames=32_000, wall_time=160.0),
        dict(episode=400, success=True, frames=42_000, wall_time=210.0),
        dict(episode=500, success=True, frames=52_000, wall_time=260.0),
    ]
    rep = convergence_report(rows, evals)
    json.dumps(rep)
    assert rep["warmup_episodes"] == 20 and rep["train_episodes"] == 600
    assert rep["convergence_episode"] == 247  # the warm-up episodes are not counted
    row = rows[20 + 247]
    assert rep["convergence_frames"] == row["frames"] == (20 + 248) * 100
    assert rep["convergence_seconds"] == pytest.approx(row["wall_time"])
    assert rep["final_return"] == pytest.approx(100.0)
    assert rep["final_success_rate"] == pytest.approx(1.0)
    assert rep["solved_episode"] == 400
    assert rep["solved_frames"] == 42_000 and rep["solved_seconds"] == pytest.approx(210.0)
    assert rep["evaluations"] == 5
    assert isinstance(rep["convergence_episode"], int)
    assert isinstance(rep["convergence_frames"], int)


def test_convergence_report_without_evals_or_convergence():
    rows = make_log(n_train=30)  # fewer than a window of train episodes
    rep = convergence_report(rows, None)
    assert rep["convergence_episode"] is None
    assert rep["convergence_frames"] is None and rep["convergence_seconds"] is None
    assert rep["solved_episode"] is None and rep["solved_frames"] is None
    assert rep["evaluations"] == 0
    json.dumps(rep)


def test_csv_round_trip_and_column_dict(tmp_path):
    rows = make_log(n_warm=5, n_train=120, step_at=20)
    path = tmp_path / "logs" / "episodes.csv"
    write_episode_csv(path, rows)
    header = path.read_text().splitlines()[0]
    assert header == ",".join(rows[0])  # the rows' own column order
    cols = read_episode_csv(path)
    assert cols["episode"].dtype.kind == "i"
    assert cols["return"].dtype.kind == "f"
    assert cols["success"].dtype == bool and cols["collision"].dtype == bool
    assert cols["phase"][0] == "warmup" and cols["phase"][-1] == "train"
    np.testing.assert_allclose(cols["wall_time"], [r["wall_time"] for r in rows])

    eval_path = tmp_path / "evals.csv"
    write_episode_csv(eval_path, {"episode": np.array([10, 20]), "success": np.array([False, True])})
    ev = read_episode_csv(eval_path)
    assert ev["success"].tolist() == [False, True]

    rep_rows = convergence_report(rows, [dict(episode=10, success=False), dict(episode=20, success=True)])
    rep_csv = convergence_report(cols, ev)
    assert rep_csv == rep_rows
    assert rep_csv["solved_episode"] == 20
    assert rep_csv["solved_frames"] is None  # the eval log has no frames column


def test_forward_solved_episode_and_last_success_by_direction():
    # 6 train episodes alternating directions: forward successes F F T (last three forward),
    # backward successes T F T.
    rows = [dict(episode=i, phase="train", direction="forward" if i % 2 == 0 else "backward", success=s,
                 **{"return": 1.0}, frames=10 * (i + 1), wall_time=float(i))
            for i, s in enumerate([False, True, False, False, True, True])]
    evals = [dict(episode=2, frames=30, success=True, forward_outcome="timeout"),
             dict(episode=4, frames=50, success=True, forward_outcome="success"),
             dict(episode=6, frames=70, success=True, forward_outcome="success")]
    rep = convergence_report(rows, evals)
    assert rep["solved_episode"] == 2  # the plan (joined or not) succeeded from the first evaluation
    assert rep["forward_solved_episode"] == 4 and rep["forward_solved_frames"] == 50
    assert rep["last100_success_forward"] == pytest.approx(1 / 3)
    assert rep["last100_success_backward"] == pytest.approx(2 / 3)
    evals[-1]["forward_outcome"] = "collision"  # the last evaluation failed: not stably solved
    assert convergence_report(rows, evals)["forward_solved_episode"] is None
    # logs written before these columns existed
    old = convergence_report(rows, [dict(episode=2, success=True)])
    assert old["forward_solved_episode"] is None


def test_worst_window_after_the_stably_solved_evaluation():
    # 300 train episodes alternating directions; the forward boat fails episodes 100-139 (20 of its
    # own), the backward boat never fails after episode 60.
    rows = [dict(episode=i, phase="train", direction="forward" if i % 2 == 0 else "backward",
                 success=not (i % 2 == 0 and 100 <= i < 140) and not (i % 2 == 1 and i < 60), **{"return": 1.0})
            for i in range(300)]
    evals = [dict(episode=e, success=True, forward_outcome="success") for e in (50, 100, 150)]
    rep = convergence_report(rows, evals)
    assert rep["forward_solved_episode"] == 50
    # forward episodes from 50 on: 125 of them (50, 52, ..., 298); the worst 100 hold all 20 failures
    assert rep["worst100_success_forward"] == pytest.approx(0.80)
    # backward episodes from 51 on: 125; the 5 failures (51-59) sit in the first window only
    assert rep["worst100_success_backward"] == pytest.approx(0.95)
    # too few episodes after the solved point: no window
    evals.append(dict(episode=250, success=True, forward_outcome="success"))
    evals[0]["forward_outcome"] = evals[1]["forward_outcome"] = evals[2]["forward_outcome"] = "collision"
    rep = convergence_report(rows, evals)
    assert rep["forward_solved_episode"] == 250
    assert rep["worst100_success_forward"] is None and rep["worst100_success_backward"] is None
    evals[-1]["forward_outcome"] = "timeout"  # never stably solved
    assert convergence_report(rows, evals)["worst100_success_forward"] is None
