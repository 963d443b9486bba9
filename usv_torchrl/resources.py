"""Where the data shipped with usv-torchrl lives: the Hydra config, its scenario presets, the actors.

In a checkout (``pip install -e .``, or the repository on ``sys.path``) they are the repository's
top-level ``conf/`` and ``models/``. An installed wheel carries the same folders as package data,
``usv_torchrl/conf`` and ``usv_torchrl/models`` (``pyproject.toml`` maps the top-level folders
there), so the entry points work from any directory. This module imports nothing heavy: the
scenario CLI and ``import usv_torchrl`` use it without torch.
"""

from __future__ import annotations

import os
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent

#: Where the folders are looked for, in order: inside the installed package (a wheel), then beside
#: it (the repository root of a checkout).
_ROOTS = (_PACKAGE, _PACKAGE.parent)

#: The suffix of a shipped actor file (``models/<name>.pt``).
MODEL_SUFFIX = ".pt"


def _find(name: str, marker: str) -> Path:
    """The first ``<root>/<name>`` holding ``marker``; the packaged location if there is none."""
    for root in _ROOTS:
        if (root / name / marker).exists():
            return root / name
    return _PACKAGE / name


def conf_dir() -> Path:
    """The Hydra config directory (``config.yaml``, ``evaluate.yaml``, ``scenario/``, ``algo/``, ...)."""
    return _find("conf", "config.yaml")


def preset_dir() -> Path:
    """The scenario presets (``conf/scenario/<name>.yaml``), each a valid scenario file."""
    return conf_dir() / "scenario"


def models_dir() -> Path:
    """The shipped trained actors (``models/generalist.pt``, ``generalist_local.pt``, ``generalist_traffic.pt``)."""
    for root in _ROOTS:
        d = root / "models"
        if d.is_dir() and any(d.glob(f"*{MODEL_SUFFIX}")):
            return d
    return _PACKAGE / "models"


def shipped_models() -> dict[str, Path]:
    """``{name: path}`` of the shipped actors, e.g. ``{"generalist": .../models/generalist.pt}``."""
    return {p.stem: p for p in sorted(models_dir().glob(f"*{MODEL_SUFFIX}"))}


def resolve_model(checkpoint: str | os.PathLike) -> str | os.PathLike | Path:
    """``checkpoint`` itself if it names an existing file or directory, else the shipped actor it names.

    A shipped actor can be named ``generalist``, ``generalist.pt`` or ``models/generalist.pt``; the
    last is how the README spells it in a checkout, and from any other directory (or an installed
    wheel) it now means the installed copy. Anything else (a missing path, ``apf``) comes back
    unchanged, so the caller's own error or built-in names apply.
    """
    path = Path(checkpoint)
    if path.exists():
        return checkpoint
    parts = path.parts
    if len(parts) == 2 and parts[0] == "models":
        parts = parts[1:]
    if len(parts) != 1 or path.suffix not in ("", MODEL_SUFFIX):
        return checkpoint
    return shipped_models().get(path.stem, checkpoint)
