"""Model files are safe to load and say what they are (README "Sharing models safely").

* Checkpoints and actor files load with ``torch.load(..., weights_only=True)``: a file whose pickle
  calls code is refused, and nothing in it runs; what a run saves beyond tensors (segment trees,
  the RNG states) round-trips as tensors and plain types.
* Every file carries a header (format version, kind, package version, algorithm family,
  observation layout); a header that does not fit this version or the file is refused, naming
  what differs.
* Files of the first release still load: its actor files (the shipped models) as they are, its
  training checkpoints (pickled numpy state) with the explicit opt-in, which also upgrades them.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictPrioritizedReplayBuffer

from usv_torchrl import __version__
from usv_torchrl.envs.usv_env import CURRENT_FIELDS, OBSERVATION_FIELDS, OBSTACLE_FIELDS, VESSEL_FIELDS
from usv_torchrl.errors import CheckpointError, CheckpointNotFoundError
from usv_torchrl.training.checkpoint import (
    ACTOR_FORMAT,
    FORMAT_VERSION,
    TRUST_OPTION,
    export_actor,
    load_checkpoint,
    read_header,
    rng_state,
    save_checkpoint,
    set_rng_state,
    trusting_checkpoints,
)

ROOT = Path(__file__).resolve().parents[1]
# The CLIs as a user runs them: no HYDRA_FULL_ERROR (it would show tracebacks of user errors).
CLI_ENV = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
CLI_ENV.update(CI="true", OMP_NUM_THREADS="1")
#: (algo name, guidance) of each shipped actor file
SHIPPED = {"generalist.pt": ("generalist_route", "route"), "generalist_local.pt": ("generalist", "none")}
REFUSAL_TAIL = (f" (a file that calls code could run anything); training checkpoints of older usv_torchrl "
                f"releases do this too: pass {TRUST_OPTION} only if you trust where the file came from")


def _cli(module: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, env=CLI_ENV, capture_output=True,
                          text=True, timeout=300)


def _layout(dim: int, k: int | None, guidance: str) -> dict:
    return {"dim": dim, "k_nearest": k, "guidance": guidance, "fields": list(OBSERVATION_FIELDS),
            "obstacle_fields": list(OBSTACLE_FIELDS)}


def _training_state(family: str = "ddpg", k: int = 5) -> dict:
    """The parts of a training checkpoint that its header is derived from and the exporter reads."""
    return {
        "config": {"algo": {"name": f"tiny_{family}", "family": family}, "seed": 0},
        "observation_dim": 15 + 4 * k, "env_options": {"k_nearest": k, "guidance": "none"},
        "scenario": None, "algorithm": {"actor": {"0.weight": torch.arange(6.0).reshape(2, 3)}},
        "counters": {"frames": 8},
    }


def _rewrite(path: Path, edit) -> Path:
    """Change a saved file's contents as a hand-edited or foreign file would."""
    raw = torch.load(path, weights_only=True)
    edit(raw)
    torch.save(raw, path)
    return path


def _buffer() -> TensorDictPrioritizedReplayBuffer:
    return TensorDictPrioritizedReplayBuffer(alpha=0.6, beta=0.4, storage=LazyTensorStorage(16), batch_size=4)


def _draws() -> tuple:
    """One draw of each generator that a checkpoint's RNG state restores."""
    return torch.rand(3), np.random.rand(3), random.random()


def _assert_same_draws(got: tuple, want: tuple) -> None:
    assert torch.equal(got[0], want[0]) and np.array_equal(got[1], want[1]) and got[2] == want[2]


class _Payload:
    """Unpickling this calls ``os.system``: what a malicious model file does."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


# ------------------------------------------------------------------ the shipped models


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_models_load_with_weights_only_as_format_1(name):
    path = ROOT / "models" / name
    assert torch.load(path, weights_only=True)["format"] == ACTOR_FORMAT  # no opt-in, no rewrite needed
    header = load_checkpoint(path)["header"]
    # Format 1 (no stored header): derived from the file's config and env options.
    assert header == {"format_version": 1, "kind": "actor", "package_version": "", "family": "ddpg",
                      "observation": _layout(47, 8, SHIPPED[name][1])}


def test_the_traffic_model_is_a_format_2_file_with_its_vessel_layout():
    path = ROOT / "models" / "generalist_traffic.pt"
    assert torch.load(path, weights_only=True)["format"] == ACTOR_FORMAT
    header = read_header(path)
    assert header["format_version"] == FORMAT_VERSION and header["kind"] == "actor" and header["family"] == "ddpg"
    obs = header["observation"]
    assert (obs["dim"], obs["k_nearest"], obs["k_vessels"], obs["guidance"]) == (15 + 4 * 8 + 7 * 3, 8, 3, "route")
    assert obs["vessel_fields"] == list(VESSEL_FIELDS)


# ------------------------------------------------------------------ safe loading


def test_a_malicious_pickle_is_refused_and_its_payload_never_runs(tmp_path):
    marker = tmp_path / "pwned"
    evil = tmp_path / "model.pt"
    torch.save({"format": ACTOR_FORMAT, "config": {"algo": {"family": "ddpg"}}, "x": _Payload(marker)}, evil)
    message = f"{evil}: refused to load: unpickling it would call {os.system.__module__}.system{REFUSAL_TAIL}"

    with pytest.raises(CheckpointError) as info:
        load_checkpoint(evil)
    assert str(info.value) == message
    with pytest.raises(CheckpointError):
        read_header(evil)
    assert not marker.exists()

    # The payload is live: the unpickler of the first release (weights_only=False) runs it.
    torch.load(evil, weights_only=False)
    assert marker.exists()


@pytest.mark.e2e
def test_evaluate_refuses_a_malicious_file_in_one_line_and_runs_nothing(tmp_path):
    marker = tmp_path / "pwned"
    evil = tmp_path / "model.pt"
    torch.save({"format": ACTOR_FORMAT, "x": _Payload(marker)}, evil)
    proc = _cli("usv_torchrl.evaluate", f"checkpoint={evil}", f"hydra.run.dir={tmp_path / 'hydra'}")
    assert proc.returncode == 1
    assert proc.stderr == (f"usv_torchrl.evaluate: error: {evil}: refused to load: unpickling it would call "
                           f"{os.system.__module__}.system{REFUSAL_TAIL}\n")
    assert not marker.exists()


def test_state_beyond_tensors_round_trips_and_loads_with_weights_only(tmp_path):
    # A prioritized buffer's sampler holds TorchRL's C++ segment trees; the collector's carrier
    # is a TensorDict; the RNG states come from torch, numpy and Python.
    buffer = _buffer()
    buffer.extend(TensorDict({"observation": torch.randn(10, 3), "td_error": torch.rand(10)}, [10]))
    buffer.update_priority(torch.arange(10), torch.linspace(0.1, 2.0, 10))
    carrier = TensorDict({"observation": torch.randn(4, 3), "collector": {"traj_ids": torch.arange(4)}}, [4])
    path = save_checkpoint(tmp_path / "last.pt", {"buffer": buffer.state_dict(), "carrier": carrier,
                                                  "rng": rng_state()})
    expected = _draws()  # the draws after the save

    assert set(torch.load(path, weights_only=True)) == {"header", "buffer", "carrier", "rng"}
    state = load_checkpoint(path)
    restored = _buffer()
    restored.load_state_dict(state["buffer"])
    for tree in ("_sum_tree", "_min_tree"):
        a, b = getattr(buffer.sampler, tree), getattr(restored.sampler, tree)
        assert type(a) is type(b) and np.array_equal(a.__getstate__()[0], b.__getstate__()[0])
    assert restored.sampler._sum_tree.query(0, 10) == pytest.approx(buffer.sampler._sum_tree.query(0, 10))
    # The storage's state dict keeps its attributes (the batch size), so the buffer takes more data.
    restored.extend(TensorDict({"observation": torch.randn(3, 3), "td_error": torch.rand(3)}, [3]))
    assert len(restored) == 13 and restored.storage._storage.batch_size == (16,)
    kept = restored.storage._storage["observation"][:10]
    assert torch.equal(kept, buffer.storage._storage["observation"][:10])
    assert (state["carrier"] == carrier).all() and state["carrier"].batch_size == carrier.batch_size
    set_rng_state(state["rng"])
    _assert_same_draws(_draws(), expected)


def test_state_that_cannot_be_stored_safely_is_a_bug_named_by_its_path(tmp_path):
    with pytest.raises(TypeError, match=r"cannot store a builtins\.object at /a/b\[1\] as tensors and plain"):
        save_checkpoint(tmp_path / "last.pt", {"a": {"b": [1, object()]}})
    assert list(tmp_path.iterdir()) == []  # neither the file nor its temporary


def test_a_save_is_atomic(tmp_path):
    path = save_checkpoint(tmp_path / "checkpoints" / "last.pt", _training_state())
    assert sorted(p.name for p in path.parent.iterdir()) == ["last.pt"]
    save_checkpoint(path, dict(_training_state(), counters={"frames": 16}))  # replaces it
    assert load_checkpoint(path)["counters"] == {"frames": 16}
    assert sorted(p.name for p in path.parent.iterdir()) == ["last.pt"]


# ------------------------------------------------------------------ not a checkpoint


def _not_checkpoints(tmp_path: Path) -> list[tuple[str, Path, str]]:
    text = tmp_path / "garbage.pt"
    text.write_text("garbage\n")
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    real = save_checkpoint(tmp_path / "real.pt", _training_state())
    cut = tmp_path / "cut.pt"
    cut.write_bytes(real.read_bytes()[:1000])
    other_zip = tmp_path / "other.zip"
    with zipfile.ZipFile(other_zip, "w") as z:
        z.writestr("notes.txt", "hello")
    a_list = tmp_path / "list.pt"
    torch.save([1, 2], a_list)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(2)}, foreign)
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    not_torch = "not a checkpoint (not a file written by torch.save, or cut short)"
    return [
        ("text", text, f"{text}: {not_torch}"),
        ("empty", empty, f"{empty}: {not_torch}"),
        ("cut short", cut, f"{cut}: {not_torch}"),
        # (torch's own reason follows, in its words)
        ("another zip", other_zip, f"{other_zip}: not a checkpoint or damaged ("),
        ("a list", a_list, f"{a_list}: not a usv_torchrl checkpoint (it holds a list)"),
        ("a bare state dict", foreign, f"{foreign}: not a usv_torchrl checkpoint (no header, no config)"),
        ("missing", tmp_path / "missing.pt", f"no checkpoint at {tmp_path / 'missing.pt'}"),
        ("run dir without checkpoint", run_dir,
         f"no checkpoint at {run_dir} (looked for {run_dir / 'checkpoints' / 'last.pt'})"),
    ]


def test_a_file_that_is_not_a_checkpoint_is_one_clear_error(tmp_path):
    for what, path, message in _not_checkpoints(tmp_path):
        with pytest.raises(CheckpointError) as info:
            load_checkpoint(path)
        got = str(info.value)
        assert got == message or (message.endswith("(") and got.startswith(message)), what
        assert "\n" not in got
    with pytest.raises(CheckpointNotFoundError):  # also a FileNotFoundError, as before
        load_checkpoint(tmp_path / "missing.pt")


# ------------------------------------------------------------------ the header


def test_the_header_says_what_the_file_is(tmp_path):
    path = save_checkpoint(tmp_path / "last.pt", _training_state())
    header = torch.load(path, weights_only=True)["header"]
    assert header == {"format_version": FORMAT_VERSION, "kind": "checkpoint", "package_version": __version__,
                      "family": "ddpg", "observation": _layout(35, 5, "none")}
    assert load_checkpoint(path)["header"] == header == read_header(path)
    # A bare state (no config, no observation) still says its format, kind and writer.
    bare = save_checkpoint(tmp_path / "bare.pt", {"w": torch.ones(1)})
    assert torch.load(bare, weights_only=True)["header"] == {
        "format_version": FORMAT_VERSION, "kind": "checkpoint", "package_version": __version__}


def _set_fields(raw, i, name):
    raw["header"]["observation"]["fields"][i] = name


def _set_family(raw, family):
    raw["header"]["family"] = raw["config"]["algo"]["family"] = family


def _set_dim(raw, dim):
    raw["observation_dim"] = raw["header"]["observation"]["dim"] = dim


LAYOUT = "{f}: observation layout of usv_torchrl {v} differs from this usv_torchrl {v}'s: "
#: case -> (how the file is changed, the message; {f}: the file, {v}: the package version)
HEADER_EDITS = {
    "newer format": (lambda raw: raw["header"].update(format_version=FORMAT_VERSION + 1),
                     "{f}: checkpoint format 3, written by usv_torchrl {v}, is newer than usv_torchrl {v} "
                     "reads (up to 2); update usv_torchrl"),
    "no format version": (lambda raw: raw.update(header={"kind": "checkpoint"}),
                          "{f}: not a usv_torchrl checkpoint (its header has no format version)"),
    "unknown family": (lambda raw: _set_family(raw, "sac"),
                       "{f}: algorithm family 'sac' (written by usv_torchrl {v}) is not one usv_torchrl {v} "
                       "knows: cper_maddpg, ddpg, dqn, td3"),
    "family differs from the config": (lambda raw: raw["header"].update(family="td3"),
                                       "{f}: the header says algorithm family 'td3', the file's "
                                       "config.algo.family is 'ddpg'"),
    "a renamed feature": (lambda raw: _set_fields(raw, 4, "goal_distance / 20"),
                          LAYOUT + "feature 4 is 'goal_distance / 20' in the file, "
                                   "'goal_distance / obs_scale' here"),
    "an extra obstacle feature": (lambda raw: raw["header"]["observation"]["obstacle_fields"].append("kind"),
                                  LAYOUT + "the file has 5 obstacle features, this version 4"),
    "size does not fit k_nearest": (lambda raw: _set_dim(raw, 36),
                                    "{f}: observation_dim 36 does not fit k_nearest=5 (15 + 4 x 5 = 35)"),
    "header and env options disagree": (lambda raw: raw["env_options"].update(k_nearest=3),
                                        "{f}: the header says k_nearest=5, the file's env_options say "
                                        "k_nearest=3"),
}


@pytest.mark.parametrize("case", sorted(HEADER_EDITS))
def test_a_header_that_does_not_fit_is_refused_naming_what_differs(tmp_path, case):
    edit, message = HEADER_EDITS[case]
    path = _rewrite(save_checkpoint(tmp_path / "last.pt", _training_state()), edit)
    with pytest.raises(CheckpointError) as info:
        load_checkpoint(path)
    assert str(info.value) == message.format(f=path, v=__version__)


def test_expect_names_the_family_or_layout_asked_for(tmp_path):
    path = save_checkpoint(tmp_path / "last.pt", _training_state())
    assert load_checkpoint(path, expect={"family": "ddpg", "k_nearest": 5, "guidance": "none"})["counters"]
    for expect, what in (({"family": "td3"}, "algorithm family is 'ddpg'"),
                         ({"k_nearest": 8}, "k_nearest is 5"), ({"guidance": "route"}, "guidance is 'none'")):
        want = next(iter(expect.values()))
        with pytest.raises(CheckpointError) as info:
            read_header(path, expect=expect)
        assert str(info.value) == f"{path}: {what} in the checkpoint, {want!r} was asked for"


def _traffic_state(k_vessels: int, observe_current: bool) -> dict:
    state = _training_state()
    state["env_options"].update(k_vessels=k_vessels, observe_current=observe_current)
    state["observation_dim"] += 7 * k_vessels + 2 * observe_current
    return state


def test_vessel_slots_and_the_flow_sensor_are_in_the_header(tmp_path):
    # at their defaults (also written out) the header is as before
    default = save_checkpoint(tmp_path / "default.pt", _traffic_state(0, False))
    assert read_header(default)["observation"] == _layout(35, 5, "none")
    path = save_checkpoint(tmp_path / "traffic.pt", _traffic_state(3, True))
    layout = read_header(path)["observation"]
    assert layout == {**_layout(35 + 21 + 2, 5, "none"), "k_vessels": 3, "observe_current": True,
                      "vessel_fields": list(VESSEL_FIELDS), "current_fields": list(CURRENT_FIELDS)}
    assert load_checkpoint(path)["observation_dim"] == 58
    for edit, message in (
        (lambda raw: _set_dim(raw, 56),
         "observation_dim 56 does not fit k_nearest=5 (15 + 4 x 5 + 7 x 3 (k_vessels) + 2 (observe_current) = 58)"),
        (lambda raw: raw["env_options"].update(k_vessels=2),
         "the header says k_vessels=3, the file's env_options say k_vessels=2"),
        (lambda raw: raw["header"]["observation"]["vessel_fields"].pop(),
         "the file has 6 vessel features, this version 7"),
    ):
        path = _rewrite(save_checkpoint(tmp_path / "traffic.pt", _traffic_state(3, True)), edit)
        with pytest.raises(CheckpointError) as info:
            load_checkpoint(path)
        assert str(info.value).endswith(message), str(info.value)


# ------------------------------------------------------------------ files of the first release


def _first_release_checkpoint(path: Path) -> Path:
    """A training checkpoint as the first release wrote it: no header, numpy's RNG state pickled."""
    torch.save(dict(_training_state(), rng={"torch": torch.get_rng_state(), "numpy": np.random.get_state(),
                                            "python": random.getstate()}), path)
    return path


def test_a_first_release_checkpoint_needs_the_opt_in_and_is_upgraded_by_a_save(tmp_path):
    old = _first_release_checkpoint(tmp_path / "old.pt")
    expected = _draws()
    reconstruct = np.zeros(1).__reduce__()[0]  # what unpickling a numpy array calls
    with pytest.raises(CheckpointError) as info:
        load_checkpoint(old)
    assert str(info.value) == (f"{old}: refused to load: unpickling it would call "
                               f"{reconstruct.__module__}.{reconstruct.__name__}{REFUSAL_TAIL}")

    with trusting_checkpoints(True):  # what trust_checkpoint=true sets
        state = load_checkpoint(old)
    assert state["header"] == {"format_version": 1, "kind": "checkpoint", "package_version": "",
                               "family": "ddpg", "observation": _layout(35, 5, "none")}
    set_rng_state(state["rng"])  # the first release's numpy tuple
    _assert_same_draws(_draws(), expected)
    with pytest.raises(CheckpointError):  # the opt-in holds only within its block
        load_checkpoint(old)

    new = save_checkpoint(tmp_path / "new.pt", state)  # e.g. the next checkpoint of a resumed run
    assert torch.load(new, weights_only=True)["header"]["format_version"] == FORMAT_VERSION
    set_rng_state(load_checkpoint(new)["rng"])
    _assert_same_draws(_draws(), expected)


# ------------------------------------------------------------------ actor export


def test_export_writes_an_actor_file_with_its_own_header(tmp_path):
    checkpoint = save_checkpoint(tmp_path / "run" / "checkpoints" / "last.pt", _training_state())
    out = export_actor(tmp_path / "run", tmp_path / "actor.pt", note="tiny")
    raw = torch.load(out, weights_only=True)
    assert raw["format"] == ACTOR_FORMAT
    assert raw["header"] == {"format_version": FORMAT_VERSION, "kind": "actor",
                             "package_version": __version__, "family": "ddpg",
                             "observation": _layout(35, 5, "none")}
    assert torch.equal(raw["actor"]["0.weight"], torch.arange(6.0).reshape(2, 3))
    assert raw["trained"] == {"note": "tiny", "counters": {"frames": 8}, "source": str(tmp_path / "run")}
    with pytest.raises(CheckpointError, match="is already an exported actor file"):
        export_actor(out, tmp_path / "again.pt")
    cper = save_checkpoint(checkpoint, dict(_training_state("cper_maddpg"), algorithm={
        "actor_forward": {}, "actor_backward": {}}))
    with pytest.raises(CheckpointError) as info:
        export_actor(cper, tmp_path / "cper.pt")
    assert str(info.value) == (f"{cper}: algorithm family 'cper_maddpg' has no single actor to export "
                               "(it holds actor_forward, actor_backward)")


@pytest.mark.e2e
def test_export_with_the_opt_in_upgrades_a_first_release_checkpoint(tmp_path):
    old = _first_release_checkpoint(tmp_path / "old.pt")
    proc = _cli("usv_torchrl.export", str(old), str(tmp_path / "actor.pt"), "--trust-checkpoint")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"{tmp_path / 'actor.pt'} (")
    assert torch.load(tmp_path / "actor.pt", weights_only=True)["header"]["kind"] == "actor"


@pytest.mark.e2e
def test_evaluate_with_trust_checkpoint_loads_a_file_the_safe_loader_refuses(tmp_path):
    # The shipped local-only actor with a numpy array added: a file only the full unpickler reads.
    state = torch.load(ROOT / "models" / "generalist_local.pt", weights_only=True)
    state["trained"]["extra"] = np.arange(3)
    torch.save(state, tmp_path / "actor.pt")
    user_map = tmp_path / "map.yaml"
    user_map.write_text("size: [12, 8]\nstart: [1, 4]\ngoal: [11, 4]\nobstacles: []\n")
    proc = _cli("usv_torchrl.evaluate", f"checkpoint={tmp_path / 'actor.pt'}", f"scenario_file={user_map}",
                "trust_checkpoint=true", f"out_dir={tmp_path / 'eval'}",
                f"hydra.run.dir={tmp_path / 'hydra'}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert json.loads(proc.stdout.strip().splitlines()[-1])["success"] is True
