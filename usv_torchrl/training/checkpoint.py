"""Checkpoints and actor files: atomic, safe to load, and saying what they are.

* **Safe loading.** Files are read with ``torch.load(..., weights_only=True)``, which builds only
  tensors, plain containers and a few allowlisted types (TensorDict allowlists its own rebuild),
  and never calls other code named in the pickle. What a run saves beyond those (TorchRL's C++
  segment trees, numpy arrays such as the first release's RNG state) is stored as tensors and plain
  types by :func:`save_checkpoint` and rebuilt by :func:`load_checkpoint`. A file the safe loader
  refuses (a training checkpoint of an older release, or a malicious file) loads only under
  :func:`trusting_checkpoints` (the entry points' ``trust_checkpoint=true`` / ``--trust-checkpoint``).
* **A header.** Every file carries ``state["header"]``: the checkpoint format version, its kind
  (``checkpoint`` or ``actor``), the usv_torchrl version that wrote it, the algorithm family and
  the observation layout (size, ``k_nearest``, ``guidance``, the feature names; with vessel slots or
  the flow sensor also ``k_vessels``, ``observe_current`` and their feature names). Loading checks it
  against this version and against the file's own config; an error names what differs.
  Files without a header are format 1 (the first release); their header is derived from their
  contents.
"""

from __future__ import annotations

import os
import pickle
import random
import re
import zipfile
from collections import OrderedDict
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import torch
from tensordict import TensorDict  # also registers TensorDict's rebuild as safe for weights_only

from usv_torchrl import __version__
from usv_torchrl.algorithms import FAMILIES
from usv_torchrl.controllers.observation import observation_size
from usv_torchrl.envs.usv_env import CURRENT_FIELDS, OBSERVATION_FIELDS, OBSTACLE_FIELDS, VESSEL_FIELDS
from usv_torchrl.errors import CheckpointError, CheckpointNotFoundError
from usv_torchrl.resources import resolve_model

#: The checkpoint format this version writes. 1: the first release (no header, pickled objects);
#: 2: a header, and only what ``weights_only=True`` loads (tensors, plain types, TensorDicts).
FORMAT_VERSION = 2
#: ``format`` of an exported actor file (see :func:`export_actor`): the actor file layout, which
#: format 2 keeps (the header is added beside it).
ACTOR_FORMAT = "usv_torchrl.actor/1"
#: The opt-in, as a refused load names it (``evaluate`` and ``train resume=`` take the first spelling).
TRUST_OPTION = "trust_checkpoint=true (export, report: --trust-checkpoint)"


# ----------------------------------------------------------------------------------------------
# RNG state, as tensors and plain types
# ----------------------------------------------------------------------------------------------


def rng_state() -> dict[str, Any]:
    """The torch, numpy and Python RNG states (numpy's key as an int64 tensor: no ndarray, so the
    checkpoint loads with ``weights_only=True``)."""
    bit_generator, key, pos, has_gauss, cached_gaussian = np.random.get_state()
    numpy_state = {"bit_generator": str(bit_generator), "key": torch.from_numpy(key.astype(np.int64)),
                   "pos": int(pos), "has_gauss": int(has_gauss), "cached_gaussian": float(cached_gaussian)}
    return {"torch": torch.get_rng_state(), "numpy": numpy_state, "python": random.getstate()}


def set_rng_state(state: dict[str, Any]) -> None:
    """Restore :func:`rng_state`; also takes format 1's ``np.random.get_state()`` tuple."""
    torch.set_rng_state(state["torch"])
    np_state = state["numpy"]
    if isinstance(np_state, dict):
        np_state = (np_state["bit_generator"], np_state["key"].numpy().astype(np.uint32), np_state["pos"],
                    np_state["has_gauss"], np_state["cached_gaussian"])
    np.random.set_state(np_state)
    version, internal, gauss_next = state["python"]
    random.setstate((version, tuple(internal), gauss_next))


def seed_everything(seed: int) -> None:
    """Seed torch, numpy (the replay buffer samples with it) and Python's ``random``."""
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    random.seed(seed)


# ----------------------------------------------------------------------------------------------
# the header
# ----------------------------------------------------------------------------------------------


def _family(state: dict[str, Any]) -> str | None:
    config = state.get("config")
    algo = config.get("algo") if isinstance(config, dict) else None
    return algo.get("family", "ddpg") if isinstance(algo, dict) else None


def _k_nearest(env_options: dict[str, Any]) -> int | None:
    k = env_options.get("k_nearest")
    return None if k in (None, "all") else int(k)


def _traffic_options(env_options: dict[str, Any]) -> tuple[int, bool]:
    return int(env_options.get("k_vessels", 0)), bool(env_options.get("observe_current", False))


def observation_layout(observation_dim: int, env_options: dict[str, Any]) -> dict[str, Any]:
    """What an actor's input means: its size, ``k_nearest`` (None: every obstacle), ``guidance``
    and the names of the leading features and of each obstacle's features; with vessel slots or the
    flow sensor (appended after the obstacles) also ``k_vessels``, ``observe_current`` and their
    features' names (left out at their defaults, so that the layouts of files without them are as
    before)."""
    layout = {"dim": int(observation_dim), "k_nearest": _k_nearest(env_options),
              "guidance": env_options.get("guidance", "none"),
              "fields": list(OBSERVATION_FIELDS), "obstacle_fields": list(OBSTACLE_FIELDS)}
    k_vessels, observe_current = _traffic_options(env_options)
    if k_vessels or observe_current:
        layout.update(k_vessels=k_vessels, observe_current=observe_current, vessel_fields=list(VESSEL_FIELDS),
                      current_fields=list(CURRENT_FIELDS))
    return layout


def make_header(state: dict[str, Any], format_version: int = FORMAT_VERSION,
                package_version: str | None = None) -> dict[str, Any]:
    """The header of ``state``: from ``config.algo.family``, ``observation_dim`` and ``env_options``
    where it has them (a bare state dict gets the format, kind and version only)."""
    header: dict[str, Any] = {
        "format_version": format_version,
        "kind": "actor" if state.get("format") == ACTOR_FORMAT else "checkpoint",
        "package_version": __version__ if package_version is None else package_version,
    }
    family = _family(state)
    if family is not None:
        header["family"] = family
    if "observation_dim" in state:
        header["observation"] = observation_layout(state["observation_dim"], state.get("env_options") or {})
    return header


def _check_observation(obs: dict[str, Any], state: dict[str, Any], source: str, writer: str) -> None:
    k_vessels, observe_current = obs.get("k_vessels", 0), obs.get("observe_current", False)
    compared = [("feature", obs.get("fields"), OBSERVATION_FIELDS),
                ("obstacle feature", obs.get("obstacle_fields"), OBSTACLE_FIELDS)]
    if k_vessels:
        compared.append(("vessel feature", obs.get("vessel_fields"), VESSEL_FIELDS))
    if observe_current:
        compared.append(("current feature", obs.get("current_fields"), CURRENT_FIELDS))
    for what, have, ours in compared:
        have, ours = list(have or []), list(ours)
        if have != ours:
            common = min(len(have), len(ours))
            i = next((i for i, (a, b) in enumerate(zip(have, ours)) if a != b), common)
            detail = (f"{what} {i} is {have[i]!r} in the file, {ours[i]!r} here" if i < common
                      else f"the file has {len(have)} {what}s, this version {len(ours)}")
            raise CheckpointError(f"{source}: observation layout of {writer} differs from this usv_torchrl "
                                  f"{__version__}'s: {detail}")
    dim, k = obs.get("dim"), obs.get("k_nearest")
    n_lead, n_obstacle = len(OBSERVATION_FIELDS), len(OBSTACLE_FIELDS)
    if type(dim) is not int or not (k is None or type(k) is int):
        raise CheckpointError(f"{source}: the header's observation size {dim!r} or k_nearest {k!r} "
                              "is not an int")
    if type(k_vessels) is not int or k_vessels < 0 or type(observe_current) is not bool:
        raise CheckpointError(f"{source}: the header's k_vessels {k_vessels!r} or observe_current "
                              f"{observe_current!r} is not a non-negative int and a bool")
    # the vessel slots and the flow sensor follow the obstacle block
    n_tail = observation_size(0, k_vessels, observe_current) - n_lead
    tail = (f" + {len(VESSEL_FIELDS)} x {k_vessels} (k_vessels) + {len(CURRENT_FIELDS) * observe_current} "
            "(observe_current)") if n_tail else ""
    if k is not None and dim != n_lead + n_obstacle * k + n_tail:
        raise CheckpointError(f"{source}: observation_dim {dim} does not fit k_nearest={k} "
                              f"({n_lead} + {n_obstacle} x {k}{tail} = {n_lead + n_obstacle * k + n_tail})")
    if k is None and (dim < n_lead + n_tail or (dim - n_lead - n_tail) % n_obstacle):
        raise CheckpointError(f"{source}: observation_dim {dim} is not {n_lead} + {n_obstacle} x (obstacles){tail}")
    if "observation_dim" in state and int(state["observation_dim"]) != dim:
        raise CheckpointError(f"{source}: the header says observation_dim {dim}, the file's "
                              f"observation_dim is {int(state['observation_dim'])}")
    env = state.get("env_options")
    if isinstance(env, dict):
        k_env, current_env = _traffic_options(env)
        for key, have, said in (("k_nearest", _k_nearest(env), obs.get("k_nearest")),
                                ("guidance", env.get("guidance", "none"), obs.get("guidance")),
                                ("k_vessels", k_env, k_vessels), ("observe_current", current_env, observe_current)):
            if have != said:
                raise CheckpointError(f"{source}: the header says {key}={said!r}, the file's "
                                      f"env_options say {key}={have!r}")


#: ``expect=`` keys of :func:`load_checkpoint` and where the header keeps them.
_EXPECTABLE = {"family": ("algorithm family", lambda h: h.get("family")),
               "k_nearest": ("k_nearest", lambda h: (h.get("observation") or {}).get("k_nearest")),
               "guidance": ("guidance", lambda h: (h.get("observation") or {}).get("guidance"))}


def check_header(header: Any, state: dict[str, Any], source: str,
                 expect: dict[str, Any] | None = None) -> None:
    """Raise :class:`CheckpointError` unless ``header`` is one this version reads, agrees with the
    file's own config, and matches ``expect`` (e.g. ``{"family": "td3"}``)."""
    version = header.get("format_version") if isinstance(header, dict) else None
    if type(version) is not int or version < 1:
        raise CheckpointError(f"{source}: not a usv_torchrl checkpoint (its header has no format version)")
    writer = (f"usv_torchrl {header['package_version']}" if header.get("package_version")
              else "an older usv_torchrl")
    if version > FORMAT_VERSION:
        raise CheckpointError(f"{source}: checkpoint format {version}, written by {writer}, is newer than "
                              f"usv_torchrl {__version__} reads (up to {FORMAT_VERSION}); "
                              "update usv_torchrl")
    if header.get("kind") not in ("checkpoint", "actor"):
        raise CheckpointError(f"{source}: unknown checkpoint kind {header.get('kind')!r} in its header")
    family = header.get("family")
    if family is not None:
        if family not in FAMILIES:
            raise CheckpointError(f"{source}: algorithm family {family!r} (written by {writer}) is not one "
                                  f"usv_torchrl {__version__} knows: {', '.join(sorted(FAMILIES))}")
        if _family(state) not in (None, family):
            raise CheckpointError(f"{source}: the header says algorithm family {family!r}, the file's "
                                  f"config.algo.family is {_family(state)!r}")
    obs = header.get("observation")
    if obs is not None and not isinstance(obs, dict):
        raise CheckpointError(f"{source}: the header's observation layout is a {type(obs).__name__}, "
                              "not a dict")
    if obs is not None:
        _check_observation(obs, state, source, writer)
    for key, want in (expect or {}).items():
        what, get = _EXPECTABLE[key]
        if get(header) != want:
            raise CheckpointError(f"{source}: {what} is {get(header)!r} in the checkpoint, "
                                  f"{want!r} was asked for")


# ----------------------------------------------------------------------------------------------
# objects the safe loader would refuse, stored as tensors and plain types
# ----------------------------------------------------------------------------------------------

_TAG = "__usv_torchrl_type__"
_PLAIN = (bool, int, float, str, bytes, type(None), torch.Size, torch.dtype, torch.device)
#: TorchRL's C++ sum / min trees (a prioritized sampler's state): pickled as ``(ndarray,)``.
_SEGMENT_TREES = ("SumSegmentTreeFp32", "MinSegmentTreeFp32", "SumSegmentTreeFp64", "MinSegmentTreeFp64")


def _with_attributes(new: dict, old: dict, convert) -> dict:
    # A state dict's OrderedDict carries attributes (``_metadata``: e.g. a TensorDict's batch size).
    for name, value in vars(old).items() if type(old) is OrderedDict else ():
        setattr(new, name, convert(value))
    return new


def _encode(obj: Any, where: str) -> Any:
    if isinstance(obj, torch.Tensor) or type(obj) in _PLAIN:
        return obj
    if type(obj) in (dict, OrderedDict):
        new = type(obj)((k, _encode(v, f"{where}/{k}")) for k, v in obj.items())
        return _with_attributes(new, obj, lambda v: _encode(v, f"{where}.<attribute>"))
    if type(obj) in (list, tuple):
        return type(obj)(_encode(v, f"{where}[{i}]") for i, v in enumerate(obj))
    if type(obj) is TensorDict:  # tensordict allowlists its own rebuild for weights_only loads
        return obj
    if type(obj) is np.ndarray and obj.dtype.kind in "biuf":  # e.g. format 1's numpy RNG state
        data = obj.astype(np.int64) if obj.dtype.kind == "u" else obj.copy()  # torch lacks most uint types
        return {_TAG: "ndarray", "dtype": obj.dtype.str, "data": torch.from_numpy(data)}
    kind = type(obj)
    if kind.__module__ == "torchrl._torchrl" and kind.__name__ in _SEGMENT_TREES:
        return {_TAG: kind.__name__, "state": [torch.from_numpy(np.array(a)) for a in obj.__getstate__()]}
    # A bug, not a user error: state this module cannot store so that it loads safely.
    raise TypeError(f"checkpoint: cannot store a {kind.__module__}.{kind.__qualname__} at {where or '/'} "
                    "as tensors and plain types (convert it, or teach usv_torchrl.training.checkpoint)")


def _decode(obj: Any, source: str) -> Any:
    if type(obj) in (dict, OrderedDict):
        if _TAG not in obj:
            new = type(obj)((k, _decode(v, source)) for k, v in obj.items())
            return _with_attributes(new, obj, lambda v: _decode(v, source))
        kind = obj[_TAG]
        if kind == "ndarray":
            return obj["data"].numpy().astype(np.dtype(obj["dtype"]))
        if kind in _SEGMENT_TREES:
            import torchrl._torchrl  # here: the C++ extension, needed only by prioritized replay state

            tree = getattr(torchrl._torchrl, kind)
            out = tree.__new__(tree)
            out.__setstate__(tuple(t.numpy() for t in obj["state"]))
            return out
        raise CheckpointError(f"{source}: holds a stored object of unknown type {kind!r}")
    if type(obj) in (list, tuple):
        return type(obj)(_decode(v, source) for v in obj)
    return obj


# ----------------------------------------------------------------------------------------------
# save and load
# ----------------------------------------------------------------------------------------------


def save_checkpoint(path: str | os.PathLike, state: dict[str, Any]) -> Path:
    """Write ``state`` with its header (:func:`make_header`), as what ``weights_only=True`` loads.

    ``torch.save`` goes to a temporary file, then an atomic rename: an interrupted save never
    leaves a corrupt checkpoint behind.
    """
    path = Path(path)
    body = {k: v for k, v in state.items() if k != "header"}  # a loaded state's old header is redone
    payload = _encode({"header": make_header(body), **body}, "")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        torch.save(payload, tmp)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)
    return path


def resolve_checkpoint(path: str | os.PathLike) -> Path:
    """A checkpoint file from a path, a run directory (``checkpoints/last.pt``) or a shipped model's name."""
    p = Path(resolve_model(path))
    if p.is_dir():
        p = p / "checkpoints" / "last.pt"
    if not p.is_file():
        looked = f" (looked for {p})" if p != Path(path) else ""
        raise CheckpointNotFoundError(f"no checkpoint at {path!s}{looked}")
    return p


#: Whether loads may fall back to the full unpickler: set by :func:`trusting_checkpoints`.
_TRUST: ContextVar[bool] = ContextVar("usv_torchrl_trust_checkpoints", default=False)


@contextmanager
def trusting_checkpoints(trust: bool) -> Iterator[None]:
    """Within the block, :func:`load_checkpoint` falls back to the full unpickler (which can run any
    code in the file) for a file the safe one refuses, when ``trust`` is true.

    The entry points set it once from their opt-in (``trust_checkpoint=true``), so that the
    functions between them and the load need no argument for it.
    """
    token = _TRUST.set(bool(trust))
    try:
        yield
    finally:
        _TRUST.reset(token)


def _refused(err: Exception) -> str:
    """What the safe unpickler refused, from its message (e.g. ``posix.system``)."""
    match = re.search(r"GLOBAL ([\w.]+)", str(err))
    if match:
        return f"unpickling it would call {match.group(1)}"
    return "its pickle uses an instruction the safe loader refuses"


def _torch_load(path: Path, trust: bool, mmap: bool = False) -> Any:
    source = str(path)
    try:
        with path.open("rb"):
            pass
    except OSError as err:
        raise CheckpointError(f"{source}: cannot read ({err.strerror or err})") from None
    if not zipfile.is_zipfile(path):  # torch.save writes a zip archive
        raise CheckpointError(f"{source}: not a checkpoint (not a file written by torch.save, or cut short)")
    try:
        return torch.load(path, map_location="cpu", weights_only=True, mmap=mmap)
    except pickle.UnpicklingError as err:
        if not trust:
            raise CheckpointError(
                f"{source}: refused to load: {_refused(err)} (a file that calls code could run anything); "
                f"training checkpoints of older usv_torchrl releases do this too: pass {TRUST_OPTION} only "
                "if you trust where the file came from") from None
    except (RuntimeError, EOFError, KeyError) as err:  # a zip archive that torch.save did not write
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise CheckpointError(f"{source}: not a checkpoint or damaged ({first})") from None
    # Trusted by the user: the full unpickler, as the first release loaded every file.
    return torch.load(path, map_location="cpu", weights_only=False, mmap=mmap)


def _header_of(state: Any, source: str) -> dict[str, Any]:
    if not isinstance(state, dict):
        raise CheckpointError(f"{source}: not a usv_torchrl checkpoint (it holds a {type(state).__name__})")
    if "header" in state:
        return state["header"]
    if "config" not in state and "format" not in state:
        raise CheckpointError(f"{source}: not a usv_torchrl checkpoint (no header, no config)")
    return make_header(state, format_version=1, package_version="")  # format 1: derived


def load_checkpoint(path: str | os.PathLike, *, trust: bool | None = None,
                    expect: dict[str, Any] | None = None) -> dict[str, Any]:
    """Load a checkpoint or actor file (a path, a run directory or a shipped model's name).

    Safe by default (``weights_only=True``); ``trust`` (default: :func:`trusting_checkpoints`)
    permits the full unpickler for a file the safe one refuses. The header is checked
    (:func:`check_header`, with ``expect``) and kept under ``"header"``. Every problem with the
    file is a :class:`~usv_torchrl.errors.CheckpointError` naming it.
    """
    file = resolve_checkpoint(path)
    state = _torch_load(file, _TRUST.get() if trust is None else trust)
    header = _header_of(state, str(file))
    check_header(header, state, str(file), expect)
    state = _decode(state, str(file))
    state["header"] = header
    return state


def read_header(path: str | os.PathLike, *, trust: bool | None = None,
                expect: dict[str, Any] | None = None) -> dict[str, Any]:
    """The checked header of a checkpoint, without reading its tensors (memory-mapped)."""
    file = resolve_checkpoint(path)
    state = _torch_load(file, _TRUST.get() if trust is None else trust, mmap=True)
    header = _header_of(state, str(file))
    check_header(header, state, str(file), expect)
    return header


# ----------------------------------------------------------------------------------------------
# actor export
# ----------------------------------------------------------------------------------------------


def export_actor(checkpoint: str | os.PathLike, out_path: str | os.PathLike, **info: Any) -> Path:
    """Write the deterministic actor of a training checkpoint as a small standalone file.

    Keeps what ``usv_torchrl.evaluate`` needs to rebuild and run the actor (the algo section of
    the config, the observation size, the env options, the actor weights) and drops optimizers,
    critics, buffers and collector state. ``info`` (e.g. the training command) is stored under
    ``"trained"`` beside the run's counters. The file has its own header (kind ``actor``).
    """
    state = load_checkpoint(checkpoint)
    if state.get("format") == ACTOR_FORMAT:
        raise CheckpointError(f"{checkpoint} is already an exported actor file")
    algorithm = state.get("algorithm")
    if not isinstance(algorithm, dict) or "observation_dim" not in state:
        raise CheckpointError(f"{checkpoint}: not a training checkpoint (no algorithm state or "
                              "observation_dim)")
    if "actor" not in algorithm:
        actors = ", ".join(k for k in algorithm if k.startswith("actor"))
        raise CheckpointError(f"{checkpoint}: algorithm family {_family(state)!r} has no single actor to "
                              f"export (it holds {actors})")
    exported = {
        "format": ACTOR_FORMAT,
        "config": {"algo": state["config"]["algo"], "seed": state["config"].get("seed")},
        "observation_dim": int(state["observation_dim"]),
        "env_options": dict(state["env_options"]),
        "scenario": state.get("scenario"),
        # the actor the run evaluated (algo.eval_actor=target: the target actor's weights)
        "actor": {k: v.detach().clone() for k, v in algorithm.get("evaluated_actor", algorithm["actor"]).items()},
        "trained": dict(info, counters=dict(state.get("counters", {})), source=str(checkpoint)),
    }
    return save_checkpoint(out_path, exported)
