"""Crash-safe runs: a training run killed with SIGKILL (the OOM killer, a pre-empted job) at any
moment resumes from its last checkpoint with the logs an uninterrupted run writes.

SIGKILL cannot be caught, so unlike SIGTERM (``tests/test_train.py``) nothing is saved at the
kill: the run continues from its last periodic checkpoint and must cut the rows it logged after
that checkpoint, then log them again, once. The kills land where a real one would: at moments
found by polling the run's files, inside the resume's own rewrite of its logs (an audit hook
kills the process there), and in the middle of a row or of a checkpoint being written.
"""

from __future__ import annotations

import csv
import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from usv_torchrl.training.checkpoint import load_checkpoint, save_checkpoint

from conftest import TINY_RUN

ROOT = Path(__file__).resolve().parents[1]
CLI_ENV = os.environ | {"CI": "true", "OMP_NUM_THREADS": "1"}
# 25 training episodes, a checkpoint every 3 and an evaluation every 5: several of each in a
# run of about a second. The replay buffer is checkpointed, so a resumed run can equal an
# uninterrupted one row for row; 4096 transitions hold the run's ~300 (none is overwritten) in a
# 1 MB checkpoint instead of the default 200000's 60 MB.
RUN = [*TINY_RUN, "scenario=paper_20x20", "episodes=25", "eval.interval_episodes=5",
       "checkpoint.interval_episodes=3", "checkpoint.save_buffer=true", "algo.buffer_size=4096",
       "algo.imitation.demo_frames=0"]  # random warm-up only: the episode counts below assume it
WALL_CLOCK = "wall_time"  # the only column allowed to differ between two runs of one seed
POLL_S = 0.002
TIMEOUT_S = 90  # per wait; a run takes about 10 s on a loaded core

pytestmark = pytest.mark.e2e


# ------------------------------------------------------------------ running and killing runs


def _start(args: list[str], log: Path, hooked: bool = False) -> subprocess.Popen:
    cmd = ["-c", KILL_IN_LOG_REWRITE] if hooked else ["-m", "usv_torchrl.train"]
    with log.open("w") as out:
        return subprocess.Popen([sys.executable, *cmd, *args], cwd=ROOT, env=CLI_ENV, stdout=out,
                                stderr=subprocess.STDOUT)


def _fresh(run_dir: Path, log_dir: Path) -> subprocess.Popen:
    args = [*RUN, f"run_dir={run_dir}", f"hydra.run.dir={log_dir / 'hydra_fresh'}"]
    return _start(args, log_dir / "fresh.log")


def _resume(run_dir: Path, log_dir: Path, name: str, hooked: bool = False) -> subprocess.Popen:
    args = [f"resume={run_dir}", f"hydra.run.dir={log_dir / f'hydra_{name}'}"]
    return _start(args, log_dir / f"{name}.log", hooked=hooked)


def _wait_for(what: str, condition, proc: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + TIMEOUT_S
    while not condition():
        if proc.poll() is not None:
            pytest.fail(f"the run ended (status {proc.returncode}) before {what}:\n{log.read_text()[-3000:]}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"no {what} within {TIMEOUT_S} s:\n{log.read_text()[-3000:]}")
        time.sleep(POLL_S)


def _sigkill(proc: subprocess.Popen, log: Path) -> None:
    os.kill(proc.pid, signal.SIGKILL)
    status = proc.wait(timeout=30)
    assert status == -signal.SIGKILL, f"the run ended by itself (status {status}) before the kill:\n" \
                                      f"{log.read_text()[-3000:]}"


def _complete_lines(path: Path) -> int:
    """Rows of a CSV log written in full so far (a file being appended to may end mid-row)."""
    try:
        return max(path.read_bytes().count(b"\n") - 1, 0)
    except FileNotFoundError:  # not written yet, or being rewritten
        return 0


def _parse(lines) -> list[dict]:
    return [{k: v for k, v in r.items() if k != WALL_CLOCK} for r in csv.DictReader(lines)]


def _rows(path: Path) -> list[dict]:
    if not path.exists():  # (a lost log compares as empty)
        return []
    with path.open(newline="") as f:
        return _parse(f)


def _logs(run_dir: Path) -> tuple[list[dict], list[dict]]:
    return _rows(run_dir / "episodes.csv"), _rows(run_dir / "evals.csv")


def _assert_prefix_of(run_dir: Path, baseline: tuple[list[dict], list[dict]], when: str) -> int:
    """The rows on disk (complete lines) are the uninterrupted run's first rows; returns the episode rows."""
    for name, expected in zip(("episodes.csv", "evals.csv"), baseline):
        path = run_dir / name
        if not path.exists():
            continue
        text = path.read_text()
        complete = text[: text.rfind("\n") + 1]
        rows = _parse(complete.splitlines())
        for i, (got, want) in enumerate(zip(rows, expected)):
            assert got == want, f"{when}: {name} row {i} differs from the uninterrupted run:\n{got}\n{want}"
        assert len(rows) <= len(expected), f"{when}: {name} has {len(rows)} rows, the run {len(expected)}"
    return len(_rows(run_dir / "episodes.csv"))


def _counters(run_dir: Path) -> dict:
    return {k: v for k, v in load_checkpoint(run_dir)["counters"].items() if k != WALL_CLOCK}


# Runs usv_torchrl.train (arguments as for `python -m usv_torchrl.train`) and SIGKILLs it right
# after its first change to a log file: at the second write-open, removal, rename or truncation
# of a file named episodes.csv* or evals.csv*. In a resumed run that is the moment its cut-back
# of the logs is half done, whatever way it rewrites them (a rewrite through a temporary file
# and os.replace is killed before the replace, one that deletes and re-writes after the delete).
KILL_IN_LOG_REWRITE = r"""
import os, runpy, signal, sys

LOGS = ("episodes.csv", "evals.csv")
WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND
changes = []

def _is_log(p):
    return isinstance(p, (str, bytes, os.PathLike)) and os.path.basename(os.fsdecode(p)).startswith(LOGS)

def _hook(event, args):
    if event == "open":
        path, mode, flags = args
        writes = any(c in mode for c in "wax+") if isinstance(mode, str) else bool(flags & WRITE_FLAGS)
        hit = writes and _is_log(path)
    elif event in ("os.remove", "os.truncate"):
        hit = _is_log(args[0])
    elif event == "os.rename":  # os.rename and os.replace
        hit = _is_log(args[0]) or _is_log(args[1])
    else:
        return
    if hit:
        changes.append(f"{event} {args[:2]}")
        if len(changes) == 2:
            sys.stderr.write("killed after " + changes[0] + ", at " + changes[1] + "\n")
            sys.stderr.flush()
            os.kill(os.getpid(), signal.SIGKILL)

sys.addaudithook(_hook)
sys.argv = ["usv_torchrl.train", *sys.argv[1:]]
runpy.run_module("usv_torchrl.train", run_name="__main__", alter_sys=True)
"""


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The run never killed: its logs (episodes.csv and evals.csv rows), final counters, directory."""
    tmp = tmp_path_factory.mktemp("uninterrupted")
    proc = _fresh(tmp / "run", tmp)
    assert proc.wait(timeout=300) == 0, (tmp / "fresh.log").read_text()[-3000:]
    episodes, evals = _logs(tmp / "run")
    assert [int(r["episode"]) for r in episodes] == list(range(len(episodes))) and len(evals) >= 5
    return (episodes, evals), _counters(tmp / "run"), tmp / "run"


def _kill_after_first_checkpoint(run_dir: Path, tmp: Path, baseline) -> int:
    """A fresh run SIGKILLed as soon as its first checkpoint exists; returns the rows it left."""
    proc, log = _fresh(run_dir, tmp), tmp / "fresh.log"
    try:
        _wait_for("a first checkpoint", (run_dir / "checkpoints" / "last.pt").exists, proc, log)
        _sigkill(proc, log)
    finally:
        proc.kill()
    return _assert_prefix_of(run_dir, baseline, "after the first kill")


# ------------------------------------------------------------------ killed runs


@pytest.fixture(scope="module")
def killed_twice(tmp_path_factory, uninterrupted):
    """A run SIGKILLed after its first checkpoint, resumed, SIGKILLed again, resumed to the end."""
    baseline = uninterrupted[0]
    tmp = tmp_path_factory.mktemp("killed_twice")
    run_dir = tmp / "run"
    left = _kill_after_first_checkpoint(run_dir, tmp, baseline)

    # The resumed run, killed once it has logged 3 rows past what the killed run had left: it
    # re-logged the lost segment once, and ran on past it (possibly past a checkpoint of its own).
    # (A run ends seconds after its last row, in its final evaluation: a kill there is fine too.)
    proc, log = _resume(run_dir, tmp, "resume1"), tmp / "resume1.log"
    target = min(left + 3, len(baseline[0]))
    try:
        more = lambda: _complete_lines(run_dir / "episodes.csv") >= target  # noqa: E731
        _wait_for(f"{target} episode rows", more, proc, log)
        _sigkill(proc, log)
    finally:
        proc.kill()
    _assert_prefix_of(run_dir, baseline, "after the second kill")

    proc = _resume(run_dir, tmp, "resume2")
    assert proc.wait(timeout=300) == 0, (tmp / "resume2.log").read_text()[-3000:]
    return run_dir


def test_runs_killed_twice_resume_to_the_uninterrupted_logs(killed_twice, uninterrupted):
    (episodes_0, evals_0), counters_0, _ = uninterrupted
    episodes, evals = _logs(killed_twice)
    assert [int(r["episode"]) for r in episodes] == list(range(len(episodes)))
    assert episodes == episodes_0
    assert evals == evals_0  # the evaluations ran at the same counters, with the same policies
    assert _counters(killed_twice) == counters_0


def test_runs_killed_twice_resume_to_the_uninterrupted_scalar_logs(killed_twice, uninterrupted):
    # The logger's files (logger=csv: TorchRL's CSVLogger, one "step,value" file per scalar) are
    # logs of the run too: a resume must not leave the lost segment's values in them twice.
    reference = uninterrupted[2] / "logs" / "scalars"
    names = sorted(str(f.relative_to(reference)) for f in reference.rglob("*.csv"))
    assert "train/episode_return.csv" in names and "eval/success.csv" in names
    for name in names:
        want = (reference / name).read_text().splitlines()
        got = (killed_twice / "logs" / "scalars" / name).read_text().splitlines()
        extra = len(got) - len(want)
        assert got == want, f"logs/scalars/{name}: {len(got)} lines, the uninterrupted run's {len(want)}" + (
            f" ({extra} of them logged before the kill and again by the resume)" if extra > 0 else "")


def test_a_kill_inside_the_resumes_log_rewrite_loses_no_row(tmp_path, uninterrupted):
    baseline = uninterrupted[0]
    run_dir = tmp_path / "run"
    _kill_after_first_checkpoint(run_dir, tmp_path, baseline)
    kept = _counters(run_dir)  # what the checkpoint counts: the rows the logs must keep

    proc, log = _resume(run_dir, tmp_path, "resume1", hooked=True), tmp_path / "resume1.log"
    try:
        status = proc.wait(timeout=300)
    finally:
        proc.kill()
    where = [line for line in log.read_text().splitlines() if line.startswith("killed after")]
    assert status == -signal.SIGKILL and where, log.read_text()[-3000:]

    # The next resume continues from the same checkpoint: the rows it counts must all be there.
    episodes, evals = _logs(run_dir)
    assert episodes[: kept["episodes"]] == baseline[0][: kept["episodes"]], (
        f"episodes.csv holds {len(episodes)} rows after a SIGKILL in the resume's cut-back of the logs "
        f"({where[0]}); the checkpoint counts {kept['episodes']}"
        + ("" if (run_dir / "episodes.csv").exists() else ": the file is gone")
    )
    evaluated = [r for r in baseline[1] if int(r["frames"]) <= kept["frames"]]
    assert evals[: len(evaluated)] == evaluated


def test_a_row_torn_by_the_kill_is_not_kept(tmp_path, uninterrupted):
    # A kill in the middle of an append (a write(2) cut short, or one of the several writes of a
    # batch of rows larger than Python's 8 KiB buffer) leaves the file ending in part of a row.
    # Here: the first byte of the next row, its episode number's first digit, which parses as an
    # episode the checkpoint counts (its first checkpoint counts 10 in this run).
    baseline = uninterrupted[0]
    run_dir = tmp_path / "run"
    left = _kill_after_first_checkpoint(run_dir, tmp_path, baseline)
    path = run_dir / "episodes.csv"
    fragment = baseline[0][left]["episode"][0]
    assert int(fragment) < _counters(run_dir)["episodes"] <= left
    if path.read_bytes().endswith(b"\n"):  # (else the kill itself tore a row, rare in runs this small)
        with path.open("a", newline="") as f:
            f.write(fragment)

    proc, log = _resume(run_dir, tmp_path, "resume1"), tmp_path / "resume1.log"
    target = min(left + 3, len(baseline[0]))
    try:
        _wait_for(f"{target} episode rows", lambda: _complete_lines(path) >= target, proc, log)
        _sigkill(proc, log)
    finally:
        proc.kill()
    _assert_prefix_of(run_dir, baseline, f"after a resume from a log torn after row {left - 1}")


# ------------------------------------------------------------------ a checkpoint killed mid-write

# Saves generation 0 of a large state, waits for a line on stdin, then saves generations 1, 2, ...
# to the same path; prints each generation once its save has returned.
SAVE_LOOP = r"""
import sys
import torch
from usv_torchrl.training.checkpoint import save_checkpoint

path, n = sys.argv[1], int(sys.argv[2])
for gen in range(1000):
    state = {"generation": gen, "payload": torch.full((n,), float(gen)), "index": torch.arange(1000)}
    save_checkpoint(path, state)
    print(gen, flush=True)
    if gen == 0:
        sys.stdin.readline()
"""
PAYLOAD = 16 * 2**20  # float32 values: a 64 MiB checkpoint, tens of milliseconds to write


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _kill_mid_save(ckpt: Path) -> str:
    """SIGKILL the save loop while generation 1 is at most half written; returns the hash of
    generation 0's file."""
    proc = subprocess.Popen([sys.executable, "-c", SAVE_LOOP, str(ckpt), str(PAYLOAD)], cwd=ROOT, env=CLI_ENV,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "0"
        good, size, inode = _sha(ckpt), ckpt.stat().st_size, ckpt.stat().st_ino
        proc.stdin.write("go\n")
        proc.stdin.flush()
        deadline = time.monotonic() + TIMEOUT_S

        def half_written() -> bool:  # a file beside it (or a new one at its path) under half the size
            for f in ckpt.parent.iterdir():
                try:
                    st = f.stat()
                except FileNotFoundError:  # renamed away meanwhile
                    continue
                if (f != ckpt or st.st_ino != inode) and 0 < st.st_size < size // 2:
                    return True
            return False

        while not half_written():
            assert proc.poll() is None and time.monotonic() < deadline, "generation 1 not seen written"
            time.sleep(0.0005)
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
        return good
    finally:
        proc.kill()


def test_a_checkpoint_killed_mid_write_leaves_the_last_good_one(tmp_path):
    ckpt = tmp_path / "checkpoints" / "last.pt"
    for _ in range(3):
        good = _kill_mid_save(ckpt)
        state = load_checkpoint(tmp_path)  # a run directory resolves to checkpoints/last.pt
        if state["generation"] == 0:
            break
        # The rest of the write (32 MiB) finished before the kill landed (the test was descheduled
        # between seeing the half-written file and killing): generation 1 is whole; try again.
        assert state["generation"] == 1 and torch.equal(state["payload"], torch.ones(PAYLOAD))
    else:
        pytest.fail("three tries, and the kill never landed before generation 1's save returned")
    assert _sha(ckpt) == good  # byte for byte generation 0's file: no half-written file at the path
    assert torch.equal(state["payload"], torch.zeros(PAYLOAD))
    assert torch.equal(state["index"], torch.arange(1000))
    # The leftovers of the killed save do not stand in the way of the next one.
    save_checkpoint(ckpt, {"generation": 7, "payload": torch.ones(3)})
    after = load_checkpoint(ckpt)
    assert after["generation"] == 7 and torch.equal(after["payload"], torch.ones(3))
