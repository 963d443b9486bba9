"""Atomic checkpoints: everything a run needs to continue where it stopped."""

from __future__ import annotations

import os
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch


def rng_state() -> dict[str, Any]:
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}


def set_rng_state(state: dict[str, Any]) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])


def seed_everything(seed: int) -> None:
    """Seed torch, numpy (the replay buffer samples with it) and Python's ``random``."""
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    random.seed(seed)


def save_checkpoint(path: str | os.PathLike, state: dict[str, Any]) -> Path:
    """``torch.save`` to a temporary file, then an atomic rename: an interrupted save never
    leaves a corrupt checkpoint behind."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)
    return path


def resolve_checkpoint(path: str | os.PathLike) -> Path:
    """A checkpoint file from a file path or a run directory (``checkpoints/last.pt``)."""
    p = Path(path)
    if p.is_dir():
        p = p / "checkpoints" / "last.pt"
    if not p.is_file():
        raise FileNotFoundError(f"no checkpoint at {path!s} (looked for {p!s})")
    return p


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    return torch.load(resolve_checkpoint(path), map_location="cpu", weights_only=False)


#: ``format`` of an exported actor file (see :func:`export_actor`).
ACTOR_FORMAT = "usv_torchrl.actor/1"


def export_actor(checkpoint: str | os.PathLike, out_path: str | os.PathLike, **info: Any) -> Path:
    """Write the deterministic actor of a training checkpoint as a small standalone file.

    Keeps what ``usv_torchrl.evaluate`` needs to rebuild and run the actor (the algo section of
    the config, the observation size, the env options, the actor weights) and drops optimizers,
    critics, buffers and collector state. ``info`` (e.g. the training command) is stored under
    ``"trained"`` beside the run's counters.
    """
    state = load_checkpoint(checkpoint)
    if state.get("format") == ACTOR_FORMAT:
        raise ValueError(f"{checkpoint} is already an exported actor file")
    algorithm = state["algorithm"]
    if "actor" not in algorithm:
        raise ValueError(f"{checkpoint}: this algorithm family has no single actor to export")
    exported = {
        "format": ACTOR_FORMAT,
        "config": {"algo": state["config"]["algo"], "seed": state["config"].get("seed")},
        "observation_dim": int(state["observation_dim"]),
        "env_options": dict(state["env_options"]),
        "scenario": state.get("scenario"),
        "actor": {k: v.detach().clone() for k, v in algorithm["actor"].items()},
        "trained": dict(info, counters=dict(state.get("counters", {})), source=str(checkpoint)),
    }
    return save_checkpoint(out_path, exported)
