"""A user's mistake at any entry point is ONE line on stderr, naming the file or key, and status 1 or 2.

``train``, ``evaluate``, ``export``, ``report`` and ``scenario render`` are run on bad input: missing
or unreadable files, files that are not checkpoints, checkpoints of another family or layout,
unsafe files, bad option values, a resume directory without a checkpoint, a suite directory
without maps. Each case must end with exactly ``<prog>: error: <message>\\n`` on stderr, no
traceback. A bug is not a user error and keeps its traceback; ``HYDRA_FULL_ERROR=1`` shows the
traceback of user errors too.

The cases share one interpreter (:data:`DRIVER` calls each entry point's ``main`` with its own
``sys.argv`` and captured stderr), since starting one per case would cost an import of torch each;
one case also runs as its own process, to check the real exit status and that nothing else
reaches stderr.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
from pathlib import Path

import hydra
import numpy as np
import pytest
import torch

from usv_torchrl.cli import exit_on_user_error, run_hydra
from usv_torchrl.errors import CheckpointError, ConfigError, UserError
from usv_torchrl.evaluate import _K_NEAREST_ERROR
from usv_torchrl.scenario import Scenario, ScenarioError
from usv_torchrl.training.checkpoint import TRUST_OPTION, save_checkpoint

ROOT = Path(__file__).resolve().parents[1]
# The CLIs as a user runs them: no HYDRA_FULL_ERROR (it would show tracebacks of user errors).
CLI_ENV = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
CLI_ENV.update(CI="true", OMP_NUM_THREADS="1")

#: Runs ``[[module, argv], ...]`` (argv[1] of the process, JSON) and prints ``[[status, stderr], ...]``.
DRIVER = r"""
import contextlib, importlib, inspect, io, json, sys, traceback

cases = json.loads(sys.argv[1])
mains = {m: importlib.import_module(m).main for m in {m for m, _ in cases}}  # imports before capturing
out = []
for module, argv in cases:
    main, err = mains[module], io.StringIO()
    sys.argv = [module, *argv]
    with contextlib.redirect_stderr(err):
        try:
            status = main(argv) if inspect.signature(main).parameters else main()
        except SystemExit as exit:
            status = exit.code if isinstance(exit.code, int) else 1
        except BaseException:
            status = "uncaught: " + traceback.format_exc()
    out.append([status, err.getvalue()])
print(json.dumps(out))
"""


def _refused(path: Path) -> str:
    reconstruct = np.zeros(1).__reduce__()[0]  # what unpickling a numpy array calls
    call = f"{reconstruct.__module__}.{reconstruct.__name__}"
    return (f"{path}: refused to load: unpickling it would call {call} (a file that calls code could run "
            f"anything); training checkpoints of older usv_torchrl releases do this too: pass {TRUST_OPTION} "
            "only if you trust where the file came from")


def _training_state(family: str = "ddpg") -> dict:
    return {"config": {"algo": {"name": f"tiny_{family}", "family": family}, "seed": 0},
            "observation_dim": 35, "env_options": {"k_nearest": 5, "guidance": "none"}, "scenario": None,
            "algorithm": {"actor": {"0.weight": torch.zeros(2, 3)}}, "counters": {}}


def _cases(tmp: Path) -> list[tuple[str, list[str], int, str]]:
    """``(module, argv, status, message)``: the bad inputs, built under ``tmp``."""
    hydra_dir = f"hydra.run.dir={tmp / 'hydra'}"
    missing, garbage = tmp / "missing.pt", tmp / "garbage.pt"
    garbage.write_text("garbage\n")
    empty_run, no_maps, used_run = tmp / "empty_run", tmp / "no_maps", tmp / "used_run"
    for d in (empty_run, no_maps, used_run):
        d.mkdir()
    (used_run / "episodes.csv").write_text("episode\n")
    bad_map = tmp / "bad.yaml"
    bad_map.write_text("size: [10, 10]\nstart: [1, 1]\ngoal: [9, 9]\nobstacles:\n"
                       "- circle: {center: [5, 5], radius: -1}\n")
    with pytest.raises(ScenarioError) as bad_map_error:
        Scenario.from_yaml(bad_map)
    good_map = tmp / "good.yaml"
    good_map.write_text("size: [10, 10]\nstart: [1, 1]\ngoal: [9, 9]\nobstacles: []\n")
    a_file = tmp / "a_file"
    a_file.write_text("not a directory\n")
    ddpg = save_checkpoint(tmp / "ddpg.pt", _training_state())
    cper = save_checkpoint(tmp / "cper.pt", dict(_training_state("cper_maddpg"),
                                                 algorithm={"actor_forward": {}, "actor_backward": {}}))
    layout = save_checkpoint(tmp / "layout.pt", _training_state())
    raw = torch.load(layout, weights_only=True)
    raw["header"]["observation"]["fields"][0] = "speed / 2"
    torch.save(raw, layout)
    sac = tmp / "sac.pt"
    raw = torch.load(ddpg, weights_only=True)
    raw["header"]["family"] = raw["config"]["algo"]["family"] = "sac"
    torch.save(raw, sac)
    old = tmp / "old.pt"  # a training checkpoint of the first release: numpy's RNG state pickled
    torch.save(dict(_training_state(), rng={"numpy": np.random.get_state(), "python": random.getstate()}),
               old)
    shipped = ROOT / "models" / "generalist.pt"
    out = str(tmp / "actor.pt")
    v = __import__("usv_torchrl").__version__
    layout_msg = (f"{layout}: observation layout of usv_torchrl {v} differs from this usv_torchrl {v}'s: "
                  "feature 0 is 'speed / 2' in the file, 'speed / max_speed' here")
    sac_msg = (f"{sac}: algorithm family 'sac' (written by usv_torchrl {v}) is not one usv_torchrl {v} "
               "knows: cper_maddpg, ddpg, dqn, td3")
    not_torch = "not a checkpoint (not a file written by torch.save, or cut short)"
    looked = f"no checkpoint at {empty_run} (looked for {empty_run / 'checkpoints' / 'last.pt'})"
    ev, tr, ex = "usv_torchrl.evaluate", "usv_torchrl.train", "usv_torchrl.export"
    return [
        (ev, [f"checkpoint={missing}", hydra_dir], 1, f"no checkpoint at {missing}"),
        (ev, [f"checkpoint={garbage}", hydra_dir], 1, f"{garbage}: {not_torch}"),
        (ev, [f"checkpoint={layout}", hydra_dir], 1, layout_msg),
        (ev, [f"checkpoint={sac}", hydra_dir], 1, sac_msg),
        (ev, [f"checkpoint={empty_run}", hydra_dir], 1, looked),
        (ev, [f"checkpoint={old}", hydra_dir], 1, _refused(old)),
        (ev, ["checkpoint=apf", f"scenario_dir={no_maps}", hydra_dir], 1,
         f"scenario_dir '{no_maps}' holds no scenario file (*.yaml, *.yml)"),
        (ev, ["checkpoint=apf", f"scenario_file={bad_map}", hydra_dir], 1, str(bad_map_error.value)),
        (ev, ["checkpoint=generalist", "k_nearest=3", hydra_dir], 1, _K_NEAREST_ERROR),
        (ev, ["checkpoint=path_follower", "suite=real_waters", "guidance_margin=1", hydra_dir], 1,
         "guidance_margin= only applies to route-guided policies (apf_route, a checkpoint trained with "
         "env.guidance=route): checkpoint=path_follower plans no route"),
        (ev, [hydra_dir], 1, "checkpoint= is required: a checkpoint, a run directory, an actor file, a "
                             "shipped model's name (generalist) or one of apf, apf_route, path_follower, "
                             "shortest_path, vo, vo_colregs, vo_current, apf_moving, path_follower_replan, "
                             "vo_rollout, vo_colregs_rollout"),
        (ev, ["checkpoint=apf", "suite.n_maps=abc", hydra_dir], 2,
         "Error merging override suite.n_maps=abc: Value 'abc' of type 'str' could not be converted to "
         "Integer"),
        (tr, ["algo.tau=abc", hydra_dir], 2,
         "Error merging override algo.tau=abc: Value 'abc' of type 'str' could not be converted to Float"),
        (tr, [f"resume={empty_run}", hydra_dir], 1, looked),
        (tr, [f"resume={garbage}", hydra_dir], 1, f"{garbage}: {not_torch}"),
        (tr, [f"resume={old}", hydra_dir], 1, _refused(old)),
        (tr, [f"resume={ddpg}", "algo.family=td3", hydra_dir], 1,
         f"{ddpg}: algorithm family is 'ddpg' in the checkpoint, 'td3' was asked for"),
        (tr, [f"run_dir={used_run}", hydra_dir], 1, f"{used_run} already holds a run; pass resume={used_run} "
                                                    "to continue it"),
        (tr, [f"scenario_file={tmp / 'missing.yaml'}", f"run_dir={tmp / 'fresh_run'}", hydra_dir], 1,
         f"{tmp / 'missing.yaml'}: cannot read file (No such file or directory)"),
        (ex, [str(missing), out], 1, f"no checkpoint at {missing}"),
        (ex, [str(garbage), out], 1, f"{garbage}: {not_torch}"),
        (ex, [str(old), out], 1, _refused(old)),
        (ex, [str(cper), out], 1, f"{cper}: algorithm family 'cper_maddpg' has no single actor to export "
                                  "(it holds actor_forward, actor_backward)"),
        (ex, [str(shipped), out], 1, f"{shipped} is already an exported actor file"),
        (ex, [str(ddpg), f"{a_file}/actor.pt"], 1,
         f"{a_file}/actor.pt: cannot write ({a_file}: File exists)"),
        ("usv_torchrl.report", [str(tmp / "no_runs")], 1, f"{tmp / 'no_runs'}: no such directory"),
        ("usv_torchrl.report", [str(garbage)], 1, f"{garbage}: not a directory"),
        ("usv_torchrl.scenario.__main__", ["render", str(good_map), "-o", f"{a_file}/map.png"], 1,
         f"{a_file}/map.png: cannot write (Not a directory)"),
    ]


#: how each module names itself in its errors
PROGS = {"usv_torchrl.evaluate": "usv_torchrl.evaluate", "usv_torchrl.train": "usv_torchrl.train",
         "usv_torchrl.export": "usv_torchrl.export", "usv_torchrl.report": "usv-report",
         "usv_torchrl.scenario.__main__": "usv_torchrl.scenario"}


@pytest.mark.e2e
def test_every_entry_point_reports_a_user_error_in_one_line(tmp_path):
    cases = _cases(tmp_path)
    proc = subprocess.run([sys.executable, "-c", DRIVER, json.dumps([[m, argv] for m, argv, _, _ in cases])],
                          cwd=ROOT, env=CLI_ENV, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = json.loads(proc.stdout.strip().splitlines()[-1])
    failures = []
    for (module, argv, status, message), (got_status, got_stderr) in zip(cases, results):
        want = f"{PROGS[module]}: error: {message}\n"
        if (got_status, got_stderr) != (status, want):
            failures.append(f"{module} {argv}:\n  want {status} {want!r}\n  got  {got_status} {got_stderr!r}")
    assert not failures, "\n".join(failures)
    assert not (tmp_path / "fresh_run" / "episodes.csv").exists()  # nothing trained


@pytest.mark.e2e
def test_a_bad_override_in_its_own_process_is_one_line_and_status_2(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "usv_torchrl.train", "algo.tau=abc",
                           f"hydra.run.dir={tmp_path / 'hydra'}"],
                          cwd=ROOT, env=CLI_ENV, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    assert proc.stderr == ("usv_torchrl.train: error: Error merging override algo.tau=abc: Value 'abc' of "
                           "type 'str' could not be converted to Float\n")
    assert proc.stdout == ""


# ------------------------------------------------------------------ usv_torchrl.cli itself


def test_a_user_error_is_one_line_and_status_1(capsys, monkeypatch):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    for err in (UserError("a.pt: bad"), CheckpointError("a.pt: bad"), ConfigError("a.pt: bad"),
                ScenarioError("bad", source="a.pt")):
        with pytest.raises(SystemExit) as info, exit_on_user_error("prog"):
            raise err
        assert info.value.code == 1
        assert capsys.readouterr().err == "prog: error: a.pt: bad\n"
    with pytest.raises(SystemExit), exit_on_user_error("prog", also=(FileExistsError,)):
        raise FileExistsError("run: already holds a run\nsecond line")
    assert capsys.readouterr().err == "prog: error: run: already holds a run second line\n"


def test_a_bug_keeps_its_traceback_and_hydra_full_error_shows_user_errors_too(monkeypatch):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    for bug in (ValueError("shape mismatch"), FileNotFoundError("x"), KeyError("k")):
        with pytest.raises(type(bug)), exit_on_user_error("prog"):
            raise bug
    monkeypatch.setenv("HYDRA_FULL_ERROR", "1")
    with pytest.raises(CheckpointError), exit_on_user_error("prog"):
        raise CheckpointError("a.pt: bad")


@hydra.main(version_base="1.3", config_path=str(ROOT / "conf"), config_name="evaluate")  # any config will do
def _app(cfg) -> None:
    with exit_on_user_error("app"):
        if cfg.get("fail") == "user":
            raise UserError("a.pt: bad")
        if cfg.get("fail") == "bug":
            raise RuntimeError("a bug")


def test_run_hydra_makes_composition_errors_one_line_and_lets_bugs_through(capsys, monkeypatch, tmp_path):
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    hydra_dir = f"hydra.run.dir={tmp_path}"
    monkeypatch.setattr(sys, "argv", ["app", "+fail=[", hydra_dir])  # cannot be parsed
    with pytest.raises(SystemExit) as info:
        run_hydra(_app, "app")
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("app: error: +fail=[: no viable alternative at input '['") and err.count("\n") == 1
    monkeypatch.setattr(sys, "argv", ["app", "+fail=user", hydra_dir])
    with pytest.raises(SystemExit) as info:
        run_hydra(_app, "app")
    assert info.value.code == 1 and capsys.readouterr().err == "app: error: a.pt: bad\n"
    monkeypatch.setattr(sys, "argv", ["app", "+fail=bug", hydra_dir])
    with pytest.raises(RuntimeError, match="a bug"):
        run_hydra(_app, "app")
    assert "HYDRA_FULL_ERROR" not in os.environ  # set only for the call
